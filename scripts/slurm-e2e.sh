#!/usr/bin/env bash
# End to end on a real Slurm: a one-node cluster on this machine (munged,
# slurmctld and slurmd on loopback, no cgroups), the README's job-array script
# (shrunk: 400 members of configs/backlash_mc.toml, 4 shards) submitted with
# sbatch --array, merged, and compared byte for byte with an unsharded run;
# then again with one task requeued mid-run (scontrol requeue), whose
# --resume finishes the shard to the same bytes.
#
#   scripts/slurm-e2e.sh [PATH/TO/gearsim]     (as root; Debian 12)
#
# Without a binary it builds one (cargo build --release). It installs
# slurm-wlm and munge when missing, keeps everything else (key, configs,
# state, logs, outputs) in a temporary directory, stops its daemons on exit,
# and exits non-zero on any failure. CI (.ci/run) runs it after cargo test.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
T0=$(date +%s)
MEMBERS=400
SHARDS=4
TIMEOUT=${SLURM_E2E_TIMEOUT:-300}

at() { echo "[+$(($(date +%s) - T0)) s]"; }
say() { echo "slurm-e2e: $(at) $*"; }
pass() { echo "PASS: $(at) $*"; }
fail() {
    echo "FAIL: $*" >&2
    exit 1
}

[ "$(id -u)" = 0 ] || fail "run as root: it installs packages and starts munged, slurmctld and slurmd"

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq slurm-wlm munge >/dev/null
fi

if [ $# -ge 1 ]; then
    BIN=$(realpath "$1")
else
    say "building gearsim (release)"
    cargo build --release --quiet --bin gearsim
    BIN=$ROOT/target/release/gearsim
fi
[ -x "$BIN" ] || fail "$BIN is not an executable"

WORK=$(mktemp -d /tmp/slurm-e2e.XXXXXX)
chmod 700 "$WORK"
mkdir -p "$WORK"/{munge,state,spool,logs}
export SLURM_CONF=$WORK/slurm.conf
HOST=$(hostname -s)

stop_daemons() {
    local rc=$? pids=() pid pidfile
    set +e
    scancel --quiet --user=root >/dev/null 2>&1
    for pidfile in "$WORK/slurmd.pid" "$WORK/slurmctld.pid" "$WORK/munge/munged.pid"; do
        [ -s "$pidfile" ] && pids+=("$(cat "$pidfile")")
    done
    for pid in "${pids[@]}"; do
        kill "$pid" 2>/dev/null
    done
    # They save their state as they go: wait before removing it.
    for pid in "${pids[@]}"; do
        for _ in $(seq 100); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.1
        done
    done
    if [ "$rc" != 0 ]; then
        echo "--- logs in $WORK (kept) ---" >&2
        tail -n 20 "$WORK"/slurmctld.log "$WORK"/slurmd.log "$WORK"/logs/* 2>/dev/null >&2 || true
    else
        rm -rf "$WORK"
    fi
    exit "$rc"
}
trap stop_daemons EXIT

# munge: a fresh key and a private socket.
dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$WORK/munge/munge.key"
munged --force --key-file="$WORK/munge/munge.key" --socket="$WORK/munge/munge.socket.2" \
    --pid-file="$WORK/munge/munged.pid" --log-file="$WORK/munge/munged.log" \
    --seed-file="$WORK/munge/munged.seed"

MEM=$(free -m | awk '/^Mem:/ { print $2 }')
cat >"$SLURM_CONF" <<EOF
ClusterName=gearsim-e2e
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$WORK/munge/munge.socket.2,cred_expire=10
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
SlurmdParameters=config_overrides
SwitchType=switch/none
MpiDefault=none
ReturnToService=2
JobRequeue=1
KillWait=5
MinJobAge=600
MailProg=/bin/true
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=2 RealMemory=$MEM State=UNKNOWN
PartitionName=e2e Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -f "$SLURM_CONF" -i
slurmd -f "$SLURM_CONF"
deadline=$(($(date +%s) + 60))
until sinfo -h -N -o '%T' 2>/dev/null | grep -Eq '^idle'; do
    [ "$(date +%s)" -lt "$deadline" ] || fail "the node did not come up: $(sinfo -N 2>&1)"
    sleep 1
done
pass "one-node Slurm up ($(sinfo -V), node $HOST, CPUs=2, RealMemory=$MEM)"

# The README's job-array script, shrunk: 4 shards of the 400 members, one CPU
# each, outputs and logs in WORK, this binary, the CPU (the reference is).
extract_job_script() {
    awk '/<!-- slurm-job-array -->/ { on = 1; next } /<!-- \/slurm-job-array -->/ { on = 0 }
         on && !/^```/ { print }' README.md
}
make_job_script() { # OUT-DIR
    extract_job_script | sed \
        -e "s|--array=0-15|--array=0-$((SHARDS - 1))|" \
        -e "s|--cpus-per-task=8|--cpus-per-task=1|" \
        -e "s|--time=02:00:00|--time=00:10:00|" \
        -e "s|logs/backlash_mc_%a.log|$WORK/logs/$(basename "$1")_%a.log|" \
        -e "s|--members 1000000|--members $MEMBERS --chunk 10|" \
        -e "s|--device auto|--device cpu|" \
        -e "s|out/backlash_mc|$1|" \
        -e "s|^gearsim |$BIN |"
}
make_job_script "$WORK/out" >"$WORK/job.sbatch"
grep -q -- "--array=0-3" "$WORK/job.sbatch" && grep -q "$BIN ensemble" "$WORK/job.sbatch" ||
    fail "README.md's job-array script did not come out as expected: $(cat "$WORK/job.sbatch")"

wait_for_job() { # JOBID WHAT
    local deadline=$(($(date +%s) + TIMEOUT))
    while [ -n "$(squeue -h -j "$1" 2>/dev/null)" ]; do
        [ "$(date +%s)" -lt "$deadline" ] || fail "$2: not done after $TIMEOUT s: $(squeue -j "$1")"
        sleep 1
    done
    local states
    states=$(scontrol -o show job "$1" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c)
    if scontrol -o show job "$1" | grep -o 'JobState=[A-Z_]*' | grep -vq 'JobState=COMPLETED'; then
        fail "$2: not every task completed: $states"
    fi
}

say "unsharded reference run"
"$BIN" ensemble configs/backlash_mc.toml --members "$MEMBERS" --seed 1 --device cpu --threads 1 \
    --out "$WORK/whole" --quiet >/dev/null

# 1. The array, merged, against the unsharded run.
JOB=$(sbatch --parsable --chdir="$ROOT" "$WORK/job.sbatch")
say "submitted job array $JOB ($SHARDS tasks)"
wait_for_job "$JOB" "job array $JOB"
pass "job array $JOB: $SHARDS tasks COMPLETED"
"$BIN" merge "$WORK"/out/shard_* --out "$WORK/merged" --quiet >/dev/null
cmp "$WORK/merged/members.csv" "$WORK/whole/members.csv" ||
    fail "merged members.csv differs from the unsharded run's"
cmp "$WORK/merged/summary.csv" "$WORK/whole/summary.csv" || fail "merged summary.csv differs"
cmp "$WORK/merged/summary.json" "$WORK/whole/summary.json" || fail "merged summary.json differs"
pass "merge of $SHARDS shards: members.csv, summary.csv, summary.json byte-identical to the unsharded run ($(wc -l <"$WORK/merged/members.csv") lines)"

# 2. Again, the chunks slowed by the test hook, and task 1 requeued once it
# has some chunks and before it finishes.
make_job_script "$WORK/out2" >"$WORK/job2.sbatch"
JOB=$(sbatch --parsable --chdir="$ROOT" --open-mode=append \
    --export=ALL,GEARSIM_TEST_CHUNK_DELAY_MS=400 "$WORK/job2.sbatch")
say "submitted job array $JOB (chunks slowed) to requeue task 1"
SHARD1=$WORK/out2/shard_1
deadline=$(($(date +%s) + TIMEOUT))
until [ "$(find "$SHARD1/chunks" -name 'members-*.csv' 2>/dev/null | wc -l)" -ge 3 ]; do
    [ "$(date +%s)" -lt "$deadline" ] || fail "task 1 made no progress: $(squeue -j "$JOB")"
    sleep 0.2
done
before=$(find "$SHARD1/chunks" -name 'members-*.csv' | wc -l)
scontrol requeue "${JOB}_1"
say "requeued task ${JOB}_1 with $before of its 10 chunks done"
wait_for_job "$JOB" "job array $JOB"
grep -q '^resumed = 1$' "$SHARD1/study.toml" || fail "shard 1 was not resumed: $(cat "$SHARD1/study.toml")"
stopped=$(grep -m1 '^interrupted: ' "$WORK/logs/out2_1.log") ||
    fail "task 1's log does not show the SIGTERM stop: $(cat "$WORK/logs/out2_1.log")"
say "task 1's first run, in its log: $stopped"
pass "task ${JOB}_1 requeued mid-run (after $before chunks) and finished by its --resume (resumed = 1 in study.toml)"
"$BIN" merge "$WORK"/out2/shard_* --out "$WORK/merged2" --quiet >/dev/null
cmp "$WORK/merged2/members.csv" "$WORK/whole/members.csv" ||
    fail "after the requeue, merged members.csv differs from the unsharded run's"
cmp "$WORK/out2/shard_1/members.csv" "$WORK/out/shard_1/members.csv" ||
    fail "the requeued shard's members.csv differs from the uninterrupted shard's"
pass "after the requeue: the shard and the merged members.csv byte-identical to the uninterrupted runs"

pass "slurm-e2e in $(($(date +%s) - T0)) s"

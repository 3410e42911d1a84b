#!/usr/bin/env bash
# Runs the README's commands (the default study, its plots, a member run
# again, shards and their merge, the Sobol and grid studies, the paper cases,
# and the usual refusals) with two gearsim binaries and compares what each
# wrote: exit codes, stdout and stderr up to timings and rates, and every
# output file with wall_time_s masked. For a change that must not change
# behaviour (a refactor):
#   cargo build --release && cp target/release/gearsim /tmp/new
#   git stash; cargo build --release && cp target/release/gearsim /tmp/old; git stash pop
#   bash scripts/same-outputs.sh /tmp/old /tmp/new
# Exit 0 when everything is the same, 1 when something differs.
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
work=${3:-$(mktemp -d)}
repo=$(cd "$(dirname "$0")/.." && pwd)

run_all() { # BIN DIR
    local bin=$1 dir=$2
    rm -rf "$dir" && mkdir -p "$dir/log" && cp -r "$repo/configs" "$dir/" && cd "$dir"
    g() { local name=$1; shift; "$bin" "$@" >"log/$name.out" 2>"log/$name.err" && echo 0 >"log/$name.rc" || echo $? >"log/$name.rc"; }
    export WGPU_BACKEND=gl
    g main ensemble configs/backlash_mc.toml --out out/backlash_mc --device cpu
    g plot_main plot study out/backlash_mc --out out/backlash_mc/plots
    local n
    n=$(python3 -c "import csv; r=[x for x in csv.DictReader(open('out/backlash_mc/members.csv')) if x['status']=='ok']; print(max(r, key=lambda x: float(x['max_force_n']))['member'])")
    g member member out/backlash_mc "$n" --plot worst.png --trajectory worst.csv --config worst.toml
    g run_worst run worst.toml --device cpu
    for i in 0 1 2 3; do
        g "shard$i" ensemble configs/backlash_mc.toml --threads 1 --quiet --shard "$i/4" --out "out/backlash_mc/shard_$i" --device cpu
    done
    g merge merge out/backlash_mc/shard_{0,1,2,3} --out out/backlash_mc/all
    g merge_missing merge out/backlash_mc/shard_0 out/backlash_mc/shard_2 --out out/backlash_mc/part
    g merge_overlap merge out/backlash_mc/shard_0 out/backlash_mc/shard_0 --out out/backlash_mc/ov
    g sobol ensemble configs/tolerance_sobol.toml --out out/tolerance_sobol --device cpu
    g map ensemble configs/rattle_map.toml --out out/rattle_map --device cpu
    g plot_sobol plot study out/tolerance_sobol --out out/tolerance_sobol/plots
    g plot_map plot study out/rattle_map --out out/rattle_map/plots
    for c in paper_case1_free paper_case2_load paper_case3_sine; do
        g "run_$c" run "configs/$c.toml" --device cpu --metrics "$c.json" --trajectory "$c.csv"
    done
    g run_adaptive run configs/paper_case1_free.toml --integrator adaptive --metrics a.json
    g run_f32 run configs/paper_case1_free.toml --precision f32 --device cpu
    g plot_traj plot trajectory paper_case1_free.csv --config configs/paper_case1_free.toml --out traj.png
    g plot_traj_bad plot trajectory paper_case1_free.csv --config configs/paper_case2_load.toml --out traj2.png
    g member_out_of_range member out/backlash_mc 99999999
    g member_not_a_study member configs 1
    g resume_missing ensemble configs/backlash_mc.toml --out out/nonexistent --resume
    g resume_other ensemble configs/tolerance_sobol.toml --out out/backlash_mc --resume
    g out_exists ensemble configs/backlash_mc.toml --out out/backlash_mc
    g plot_not_a_study plot study configs --out out/not_plots
    sed 's/module_mm/modul_mm/' configs/paper_case1_free.toml >typo.toml
    g typo run typo.toml
    sed 's/^\[ensemble.vary\]/[ensemble.vary]\n"gears.teth" = { normal = [20, 1] }/' configs/backlash_mc.toml >bad_vary.toml
    g bad_vary ensemble bad_vary.toml --out out/bad_vary
    printf '[ensemble]\nmembers = 0\n' | cat configs/paper_case1_free.toml - >zero.toml
    g zero_members ensemble zero.toml --out out/zero
    g gpu_f64_on_gl ensemble configs/backlash_mc.toml --device gpu --precision f64 --members 64 --out out/g64
    g gpu_small ensemble configs/backlash_mc.toml --device gpu --members 256 --out out/g32
    g info info --json
}

(run_all "$old" "$work/old")
(run_all "$new" "$work/new")
python3 - "$work/old" "$work/new" <<'PY'
import difflib, hashlib, json, os, re, sys
a, b = sys.argv[1:3]

def log_text(path):
    t = open(path, errors="replace").read()
    t = re.sub(r"^(ensemble|run|check): .*$\n?", "", t, flags=re.M)  # progress lines
    t = re.sub(r"[0-9.]+ ?(k|M|G|T)?(members|member-steps|steps)?/s", "RATE", t)
    return re.sub(r"in [0-9.]+ ?(s|ms|min)\b", "in T", t)

def file_hash(path):
    data = open(path, "rb").read()
    name = os.path.basename(path)
    if name == "study.toml":
        data = re.sub(rb"wall_time_s = .*", b"wall_time_s = W", data)
    elif name == "manifest.json":
        j = json.loads(data)
        j.pop("wall_time_s", None)
        j.get("outputs", {}).pop("study.toml", None)  # its hash holds wall_time_s
        data = json.dumps(j, sort_keys=True).encode()
    return hashlib.sha256(data).hexdigest()

def outputs(root):
    for d, _, fs in os.walk(root):
        for f in fs:
            p = os.path.relpath(os.path.join(d, f), root)
            if not p.startswith(("log/", "configs/")):
                yield p

bad = 0
logs = sorted(os.listdir(f"{a}/log"))
for f in logs:
    x, y = log_text(f"{a}/log/{f}"), log_text(f"{b}/log/{f}")
    if x != y:
        bad += 1
        print("differs:", f)
        sys.stdout.writelines(list(difflib.unified_diff(x.splitlines(1), y.splitlines(1)))[:12])
print(f"logs: {len(logs) - bad} of {len(logs)} identical (exit code, stdout, stderr; timings and rates masked)")
fa, fb = set(outputs(a)), set(outputs(b))
differ = sorted(p for p in fa & fb if file_hash(f"{a}/{p}") != file_hash(f"{b}/{p}"))
for p in differ + sorted(fa ^ fb):
    print("differs:" if p in differ else "only in one:", p)
print(f"files: {len(fa & fb) - len(differ)} of {len(fa | fb)} identical (wall_time_s masked)")
sys.exit(1 if bad or differ or fa ^ fb else 0)
PY

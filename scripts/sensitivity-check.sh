#!/usr/bin/env bash
# Cross-checks gearsim's Sobol indices against SALib (about 8 s on 2 shared
# cores with the binary that `cargo test` built).
#
#   bash scripts/sensitivity-check.sh [PYTHON] [GEARSIM]
#
# With GEARSIM (e.g. target/debug/gearsim, which `cargo test` builds
# optimised) it uses that binary, else it builds the release binary; runs two
# small Sobol studies derived from
# configs/tolerance_sobol.toml (64 base rows, 384 members of 5 ms): the
# config's own tolerance stack, and a wide centre-distance tolerance on a
# small design backlash that jams some members (so that dropped base rows
# are checked too); then scripts/salib-crosscheck.py compares S1 and ST of
# every metric with SALib's sobol.analyze to 1e-9. PYTHON (default python3)
# must have SALib, numpy and pandas: pip install SALib numpy pandas.
set -euo pipefail
cd "$(dirname "$0")/.."
python=${1:-python3}
gearsim=${2:-}
"$python" -c "import SALib, numpy, pandas" || {
    echo "error: $python lacks SALib/numpy/pandas: pip install SALib numpy pandas" >&2
    exit 2
}
if [ -z "$gearsim" ]; then
    cargo build --release --quiet
    gearsim=target/release/gearsim
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
small() {
    sed -e 's/^base_samples = .*/base_samples = 64/' -e 's/^duration_s = .*/duration_s = 0.005/' \
        configs/tolerance_sobol.toml
}
small > "$work/plain.toml"
small | sed -e 's/^backlash_mm = .*/backlash_mm = 0.01/' \
    -e 's/sd = 0.01 }, min = -0.027, max = 0.027/sd = 0.03 }, min = -0.08, max = 0.08/' > "$work/jams.toml"
for name in plain jams; do
    "$gearsim" ensemble "$work/$name.toml" --out "$work/$name" --quiet > "$work/$name.txt"
    "$python" scripts/salib-crosscheck.py "$work/$name"
done
grep -q "base rows dropped whole" "$work/jams/sensitivity.json" || {
    echo "error: the jamming study dropped no base row; the check of dropped rows did not run" >&2
    exit 1
}

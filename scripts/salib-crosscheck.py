#!/usr/bin/env python3
"""Cross-check a gearsim Sobol study against SALib.

    python3 scripts/salib-crosscheck.py STUDY_DIR [--tolerance 1e-9]

Reads STUDY_DIR/members.csv and STUDY_DIR/sensitivity.csv of a study with
design = "sobol", runs SALib's sobol.analyze(problem, Y,
calc_second_order=False) on members.csv for every metric and for the rattle
indicator (impacts_back > 0), and compares its S1 and ST point estimates
with gearsim's. Base rows (A, AB_1 .. AB_d, B) with a member whose status is
not ok are dropped whole, as gearsim drops them. Needs SALib, numpy and
pandas (pip install SALib numpy pandas). Exit 0 when every index agrees
within the tolerance, 1 on a mismatch, 2 on bad input.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from SALib.analyze import sobol

METRICS = [
    "impacts_drive", "impacts_back", "max_impact_velocity_m_s", "max_force_n",
    "max_penetration_m", "drive_contact_fraction", "back_contact_fraction",
    "separated_fraction", "dte_mean_m", "dte_rms_m", "dissipated_energy_j",
]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study_dir", type=Path)
    ap.add_argument("--tolerance", type=float, default=1e-9)
    args = ap.parse_args()
    d_ = args.study_dir
    try:
        members = pd.read_csv(d_ / "members.csv", keep_default_na=False, dtype={"status": str})
        ours = pd.read_csv(d_ / "sensitivity.csv")
        report = json.loads((d_ / "sensitivity.json").read_text())
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    inputs = report["inputs"]
    d = len(inputs)
    step = d + 2
    if len(members) % step != 0:
        print(f"error: {len(members)} members is not a multiple of d + 2 = {step}", file=sys.stderr)
        return 2
    ok = (members["status"] == "ok").to_numpy().reshape(-1, step).all(axis=1)
    rows = np.repeat(ok, step)
    used = members[rows]
    print(f"{d_}: {int(ok.sum())} of {len(ok)} base rows used, {d} inputs")
    problem = {"num_vars": d, "names": inputs, "bounds": [[0.0, 1.0]] * d}
    worst = 0.0
    failures = 0
    for metric in METRICS + ["rattle"]:
        if metric == "rattle":
            y = (used["impacts_back"].astype(float) > 0).astype(float).to_numpy()
        else:
            y = used[metric].astype(float).to_numpy()
        mine = ours[ours["metric"] == metric].set_index("input")
        if np.ptp(y) == 0:
            if mine["S1"].notna().any():
                print(f"MISMATCH {metric}: constant output, yet gearsim gives indices")
                failures += 1
            continue
        si = sobol.analyze(problem, y, calc_second_order=False, num_resamples=2, seed=1)
        for k, name in enumerate(inputs):
            for index in ("S1", "ST"):
                theirs = float(si[index][k])
                got = float(mine.loc[name, index])
                diff = abs(theirs - got)
                worst = max(worst, diff)
                if not diff <= args.tolerance:
                    print(f"MISMATCH {metric} {name} {index}: gearsim {got!r}, SALib {theirs!r} (|diff| {diff:.3g})")
                    failures += 1
    print(f"largest |gearsim - SALib| over S1 and ST: {worst:.3g} (tolerance {args.tolerance:g})")
    if failures:
        print(f"{failures} indices differ", file=sys.stderr)
        return 1
    print("all indices agree with SALib")
    return 0


if __name__ == "__main__":
    sys.exit(main())

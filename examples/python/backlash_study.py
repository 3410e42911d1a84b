"""The default study (configs/backlash_mc.toml) from Python: rattle
probability over bins of the effective backlash, with pandas and matplotlib.

    pip install "./python[pandas]" matplotlib
    python examples/python/backlash_study.py                # 10 000 members
    python examples/python/backlash_study.py --members 500  # a quick look

Writes backlash_rattle.png (or --figure PATH) and prints the table.
"""

import argparse
from pathlib import Path

import matplotlib
import pandas as pd

matplotlib.use("Agg")  # a file, no window
import matplotlib.pyplot as plt  # noqa: E402

import gearsim  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=REPO / "configs" / "backlash_mc.toml", type=Path)
    parser.add_argument("--members", type=int, default=None, help="default: the config's 10 000")
    parser.add_argument("--device", default="auto", help="auto, cpu or gpu")
    parser.add_argument(
        "--out", type=Path, default=None, help="keep the study directory here (a second run reads it back)"
    )
    parser.add_argument("--bins", type=int, default=8, help="backlash bins")
    parser.add_argument("--figure", type=Path, default=Path("backlash_rattle.png"))
    args = parser.parse_args()

    # resume: with --out, a second run reads the finished study back
    study = gearsim.ensemble(
        args.config, members=args.members, device=args.device, out=args.out, resume=args.out is not None
    )
    print(study)
    rattle = study.summary["rattle"]
    print(f"rattle probability {rattle['share']:.3f} over {rattle['of_members']} members")

    df = study.to_pandas()
    ok = df[df.status == "ok"].copy()
    ok["backlash_um"] = ok.backlash_m * 1e6
    ok["rattles"] = ok.impacts_back > 0
    ok["bin"] = pd.cut(ok.backlash_um, bins=args.bins)
    table = ok.groupby("bin", observed=True).agg(
        members=("rattles", "size"), rattle_probability=("rattles", "mean"), backlash_um=("backlash_um", "mean")
    )
    print(table.to_string(float_format=lambda x: f"{x:.3f}"))

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(table.backlash_um, table.rattle_probability, marker="o")
    ax.set_xlabel("effective backlash B [µm] (bin mean)")
    ax.set_ylabel("rattle probability (back-flank impact)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{len(df)} members, {study.report['device']} {study.report['precision']}")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.figure, dpi=120)
    print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()

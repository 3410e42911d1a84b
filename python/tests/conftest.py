"""Shared helpers: the repository, the `gearsim` binary the Python results
are compared with (GEARSIM_BIN, else target/release or target/debug), and a
small study config."""

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
CONFIGS = REPO / "configs"
PAPER_CASES = ["paper_case1_free.toml", "paper_case2_load.toml", "paper_case3_sine.toml"]


def gearsim_bin() -> Path:
    env = os.environ.get("GEARSIM_BIN")
    if env:
        return Path(env).resolve()
    # the newer of the two builds (a stale one may lack newer flags)
    built = [p for p in (REPO / "target" / d / "gearsim" for d in ("release", "debug")) if p.is_file()]
    if built:
        return max(built, key=lambda p: p.stat().st_mtime)
    pytest.skip("no gearsim binary: build it (cargo build) or set GEARSIM_BIN")


def run_cli(*args, check=True, env=None, **kwargs):
    """Runs the gearsim CLI; returns the CompletedProcess."""
    done = subprocess.run(
        [str(gearsim_bin()), *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        **kwargs,
    )
    if check and done.returncode != 0:
        raise AssertionError(f"gearsim {' '.join(map(str, args))} exited {done.returncode}:\n{done.stderr}")
    return done


def small_study(tmp_path: Path, duration_s: float = 0.004) -> Path:
    """configs/backlash_mc.toml with a shorter simulated time (a few ms a member)."""
    text = (CONFIGS / "backlash_mc.toml").read_text()
    assert "duration_s = 0.02\n" in text
    path = tmp_path / "small_mc.toml"
    path.write_text(text.replace("duration_s = 0.02\n", f"duration_s = {duration_s}\n"))
    return path


def without_run_provenance(manifest: bytes) -> dict:
    """manifest.json without what the CLI varies from run to run itself: the
    wall time, the session (resume) count and the hash of study.toml (whose
    wall-time line it covers)."""
    m = json.loads(manifest)
    del m["wall_time_s"], m["sessions"]
    m.get("outputs", {}).pop("study.toml", None)
    return m


def study_files(directory: Path) -> dict:
    """The files of a study directory by relative path, study.toml without
    its run provenance lines (wall time, resume count) as tests/common
    compares them, manifest.json by [`without_run_provenance`]; the lock
    file left out."""
    files = {}
    for path in sorted(directory.rglob("*")):
        if not path.is_file() or path.name == ".gearsim.lock":
            continue
        rel = str(path.relative_to(directory))
        data = path.read_bytes()
        if rel == "study.toml":
            lines = data.decode().splitlines(keepends=True)
            data = "".join(
                l for l in lines if not l.startswith("wall_time_s = ") and not l.startswith("resumed = ")
            ).encode()
        if rel == "manifest.json":
            data = without_run_provenance(data)
        files[rel] = data
    return files

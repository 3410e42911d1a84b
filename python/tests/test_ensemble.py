"""gearsim.ensemble and gearsim.member against `gearsim ensemble` and
`gearsim member`: equal members, summaries and files; Ctrl-C and resume."""

import csv
import json
import os
import signal
import threading
import time

import numpy as np
import pytest

import gearsim
from conftest import CONFIGS, run_cli, small_study, study_files

MEMBERS = 48
SEED = 7


@pytest.fixture(scope="module")
def cli_study(tmp_path_factory):
    """The small study run by the CLI on the CPU."""
    tmp = tmp_path_factory.mktemp("cli")
    config = small_study(tmp)
    out = tmp / "cli"
    run_cli("ensemble", config, "--members", MEMBERS, "--seed", SEED, "--device", "cpu", "--out", out, "-q")
    return config, out


def test_members_and_summary_equal_the_cli(cli_study):
    config, out = cli_study
    study = gearsim.ensemble(config, members=MEMBERS, seed=SEED, device="cpu", progress=False)
    assert study.out is None
    with open(out / "members.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(study) == len(rows) == MEMBERS
    assert list(study.members) == list(rows[0])
    assert study.members["member"].dtype == np.int64
    # numbers are float64 (an empty cell NaN), also a column of empty cells only
    assert study.members["diverged_at_s"].dtype == np.float64
    assert study.members["max_force_n"].dtype == np.float64
    for name, column in study.members.items():
        cells = [r[name] for r in rows]
        if column.dtype.kind in "iu":
            assert column.tolist() == [int(c) for c in cells], name
        elif column.dtype.kind == "f":
            expected = np.array([float(c) if c else np.nan for c in cells])
            assert np.array_equal(column, expected, equal_nan=True), name
        else:
            assert column.tolist() == cells, name
    assert study.summary == json.loads((out / "summary.json").read_text())
    assert study.columns == [c for c in rows[0] if c in study.columns] and study.columns
    assert study.report["device"] == "cpu" and study.report["precision"] == "f64"


def test_out_writes_the_cli_files_byte_for_byte(cli_study, tmp_path):
    config, out = cli_study
    mine = tmp_path / "py"
    study = gearsim.ensemble(config, members=MEMBERS, seed=SEED, device="cpu", out=mine, progress=False)
    assert study.out == mine
    expected = study_files(out)
    assert {"members.csv", "summary.csv", "summary.json", "study.toml"} <= set(expected)
    assert study_files(mine) == expected
    # a second run into the same directory is refused, as without --resume/--force
    with pytest.raises(gearsim.ConfigError):
        gearsim.ensemble(config, members=MEMBERS, seed=SEED, device="cpu", out=mine, progress=False)
    again = gearsim.ensemble(config, members=MEMBERS, seed=SEED, device="cpu", out=mine, progress=False, overwrite=True)
    assert study_files(mine) == expected and len(again) == MEMBERS


def test_a_dict_study_equals_its_file(cli_study, tmp_path):
    config, out = cli_study
    as_dict = gearsim.load_config(config)
    assert "ensemble" in as_dict
    study = gearsim.ensemble(as_dict, members=MEMBERS, seed=SEED, device="cpu", out=tmp_path / "d", progress=False)
    assert (tmp_path / "d" / "members.csv").read_bytes() == (out / "members.csv").read_bytes()
    assert study.summary == json.loads((out / "summary.json").read_text())


def test_member_reruns_as_the_cli(cli_study, tmp_path):
    config, out = cli_study
    i = 5
    trajectory = tmp_path / "m.csv"
    metrics = tmp_path / "m.json"
    run_cli("member", out, i, "--trajectory", trajectory, "--metrics", metrics)
    result = gearsim.member(out, i)
    assert result.matches is True
    assert result.metrics == json.loads(metrics.read_text())
    with open(trajectory, newline="") as f:
        rows = list(csv.reader(f))
    assert list(result.trajectory) == rows[0]
    assert np.array_equal(result.trajectory["force_n"], np.array([float(r[7]) for r in rows[1:]]))
    assert result.device == "cpu"
    with pytest.raises(gearsim.ConfigError):
        gearsim.member(out, MEMBERS + 10)


def test_a_sobol_design_has_sensitivity_indices(tmp_path):
    text = (CONFIGS / "tolerance_sobol.toml").read_text()
    config = tmp_path / "sobol.toml"
    assert "duration_s = 0.02\n" in text and "base_samples = 2048\n" in text
    short = text.replace("duration_s = 0.02\n", "duration_s = 0.002\n")
    config.write_text(short.replace("base_samples = 2048\n", "base_samples = 16\n"))
    out = tmp_path / "cli"
    run_cli("ensemble", config, "--device", "cpu", "--out", out, "-q")
    study = gearsim.ensemble(config, device="cpu", out=tmp_path / "py", progress=False)
    assert study.sensitivity is not None
    assert study_files(tmp_path / "py") == study_files(out)
    with open(out / "sensitivity.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(study.sensitivity[next(iter(study.sensitivity))]) == len(rows)


def test_ctrl_c_stops_the_study_and_resume_completes_it_byte_for_byte(tmp_path):
    config = small_study(tmp_path, duration_s=0.01)
    members = 1200
    reference = tmp_path / "cli"
    run_cli("ensemble", config, "--members", members, "--seed", SEED, "--device", "cpu", "--out", reference, "-q", "--chunk", 24)
    out = tmp_path / "py"

    def interrupt_after_the_first_chunk():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            chunks = out / "chunks"
            if chunks.is_dir() and any(chunks.iterdir()):
                break
            time.sleep(0.005)
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Thread(target=interrupt_after_the_first_chunk, daemon=True)
    started = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        gearsim.ensemble(config, members=members, seed=SEED, device="cpu", out=out, progress=False, chunk=24)
    timer.join()
    assert not (out / "members.csv").exists(), "interrupted before the end"
    kept = list((out / "chunks").iterdir())
    assert kept, "the finished chunks are kept"
    study = gearsim.ensemble(config, members=members, seed=SEED, device="cpu", out=out, progress=False, resume=True)
    assert study.report["computed_members"] < members
    assert study_files(out) == study_files(reference)
    assert time.monotonic() - started < 300


def test_progress_is_silent_when_off_and_drawn_when_on(cli_study, capfd):
    config, _ = cli_study
    gearsim.ensemble(config, members=MEMBERS, seed=SEED, device="cpu", progress=False)
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == ""
    gearsim.ensemble(config, members=MEMBERS, seed=SEED, device="cpu", progress=True)
    # tqdm's bar or the plain line both end at done/total
    assert f"{MEMBERS}/{MEMBERS}" in capfd.readouterr().err


def test_the_gil_is_released_while_simulating():
    # paper case 3 over ten times its duration: a run of a few tenths of a second
    config = gearsim.load_config(CONFIGS / "paper_case3_sine.toml")
    config["simulation"]["duration_s"] *= 10
    ticks = []
    running = threading.Event()
    done = threading.Event()

    def count():
        running.set()
        while not done.is_set():
            ticks.append(1)
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    running.wait()
    before = len(ticks)
    started = time.monotonic()
    gearsim.run(config)
    seconds = time.monotonic() - started
    during = len(ticks) - before
    done.set()
    counter.join()
    # a Python thread ran while the run was in Rust: with the GIL held it
    # could not tick at all until the call returned (a tick is 1 ms or more)
    assert seconds > 0.02, "the run is too short to tell"
    assert during >= 5, (during, seconds)

"""Refusals are exceptions with attributes, with the CLI's messages."""

import os
import subprocess
import sys

import pytest

import gearsim
from conftest import CONFIGS, run_cli, small_study


def bad_config(tmp_path, old, new, name="bad.toml", source="paper_case1_free.toml"):
    text = (CONFIGS / source).read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    line = text[: text.index(old)].count("\n") + 1
    return path, line


def test_a_bad_value_raises_config_error_with_key_line_and_the_cli_message(tmp_path):
    path, line = bad_config(tmp_path, "module_mm = 2.0", "module_mm = -2.0")
    with pytest.raises(gearsim.ConfigError) as caught:
        gearsim.run(path)
    e = caught.value
    assert isinstance(e, ValueError)
    assert e.key == "gears.module_mm"
    assert e.line == line
    assert e.column >= 1
    assert e.file == str(path)
    cli = run_cli("run", path, "--quiet", check=False)
    assert cli.returncode == 2
    assert str(e) in cli.stderr


def test_a_misspelt_key_raises_config_error_with_the_nearest_key(tmp_path):
    path, line = bad_config(tmp_path, "face_width_mm =", "face_widht_mm =")
    with pytest.raises(gearsim.ConfigError) as caught:
        gearsim.load_config(path)
    e = caught.value
    assert e.line == line
    assert "face_width_mm" in str(e)
    cli = run_cli("run", path, "--quiet", check=False)
    assert str(e) in cli.stderr


def test_a_bad_dict_names_the_key_without_a_line():
    as_dict = gearsim.load_config(CONFIGS / "paper_case1_free.toml")
    as_dict["simulation"]["dt_s"] = 0.0
    with pytest.raises(gearsim.ConfigError) as caught:
        gearsim.run(as_dict)
    assert caught.value.key == "simulation.dt_s"
    assert caught.value.line is None and caught.value.file is None


def test_a_bad_study_key_raises_config_error_with_its_line(tmp_path):
    source = small_study(tmp_path)
    path, line = bad_config(
        tmp_path, '"load.torque1_nm.phase_rad"', '"load.torque1_nm.phase_radd"', "bad_mc.toml", source
    )
    with pytest.raises(gearsim.ConfigError) as caught:
        gearsim.ensemble(path, members=8, device="cpu", progress=False)
    e = caught.value
    assert e.line == line
    assert e.key is not None and e.key.startswith("ensemble.vary")
    cli = run_cli("ensemble", path, "--members", "8", "--device", "cpu", "--out", tmp_path / "o", "-q", check=False)
    assert cli.returncode == 2
    assert str(e) in cli.stderr


def test_bad_arguments_raise_config_error():
    config = CONFIGS / "paper_case1_free.toml"
    with pytest.raises(gearsim.ConfigError, match="integrator"):
        gearsim.run(config, integrator="euler")
    with pytest.raises(gearsim.ConfigError, match="adaptive"):
        gearsim.run(config, integrator="adaptive", precision="f32")
    with pytest.raises(gearsim.ConfigError, match="device"):
        gearsim.run(config, device="tpu")
    with pytest.raises(gearsim.ConfigError, match="config must be a path"):
        gearsim.run(42)


NO_ADAPTER = """
import gearsim, sys
config = sys.argv[1]
for call in (lambda: gearsim.run(config, device="gpu", precision="f32"),
             lambda: gearsim.ensemble(sys.argv[2], members=8, device="gpu", progress=False)):
    try:
        call()
    except gearsim.DeviceError as e:
        assert isinstance(e, RuntimeError)
        print("DeviceError:", str(e).splitlines()[0])
    else:
        raise SystemExit("no DeviceError")
"""


def test_a_missing_adapter_raises_device_error(tmp_path):
    # WGPU_BACKEND=metal: wgpu finds no adapter on Linux (tests/cli_exit_codes.rs)
    if sys.platform == "darwin":
        pytest.skip("metal exists on macOS")
    env = dict(os.environ, WGPU_BACKEND="metal")
    done = subprocess.run(
        [sys.executable, "-c", NO_ADAPTER, str(CONFIGS / "paper_case1_free.toml"), str(small_study(tmp_path))],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr + done.stdout
    assert done.stdout.count("DeviceError:") == 2


def test_a_config_without_ensemble_is_refused_as_the_cli_refuses_it(tmp_path):
    config = CONFIGS / "paper_case1_free.toml"
    with pytest.raises(gearsim.ConfigError) as caught:
        gearsim.ensemble(config, device="cpu", progress=False)
    assert caught.value.key == "ensemble" and caught.value.file == str(config)
    cli = run_cli("ensemble", config, "--device", "cpu", "--out", tmp_path / "o", "-q", check=False)
    assert cli.returncode == 2
    assert str(caught.value) in cli.stderr


def test_fix_is_the_clause_that_says_what_to_change(tmp_path):
    path, _ = bad_config(tmp_path, "teeth = [20, 80]", "teeth = [3, 80]")
    with pytest.raises(gearsim.ConfigError) as caught:
        gearsim.run(path)
    e = caught.value
    assert e.key == "gears.teeth"
    assert e.fix is not None and e.fix.startswith("use at least") and e.fix in str(e)


def finished_study(tmp_path, members=8):
    """A small finished study in tmp_path/out: its config and directory."""
    config, out = small_study(tmp_path), tmp_path / "out"
    gearsim.ensemble(config, members=members, seed=1, device="cpu", out=out, progress=False)
    return config, out


def assert_python_words(message):
    for flag in ("--resume", "--force", "--out", "--precision", "--chunk"):
        assert flag not in message, message


def test_a_second_run_into_a_study_is_refused_with_the_python_arguments(tmp_path):
    config, out = finished_study(tmp_path)
    with pytest.raises(gearsim.ConfigError) as caught:
        gearsim.ensemble(config, members=8, seed=1, device="cpu", out=out, progress=False)
    e = str(caught.value)
    assert e.startswith(f"out={str(out)!r} already holds files (") or e.startswith(f'out="{out}" already holds'), e
    assert "pass resume=True" in e and "overwrite=True" in e, e
    assert caught.value.fix.startswith("to continue the study it holds pass resume=True"), caught.value.fix
    assert_python_words(e)


def test_resume_of_another_precision_names_the_precision_argument(tmp_path):
    config, out = finished_study(tmp_path)
    with pytest.raises(gearsim.ConfigError) as caught:
        gearsim.ensemble(config, members=8, seed=1, device="cpu", precision="f32", out=out, progress=False, resume=True)
    e = str(caught.value)
    assert e.startswith(f"resume=True: {out} belongs to another study"), e
    assert 'pass precision="f64"' in e and "choose another out=" in e, e
    assert_python_words(e)


def test_resume_reads_a_finished_study_back_and_starts_a_missing_one(tmp_path, capsys):
    config, out = small_study(tmp_path), tmp_path / "new" / "mc"
    first = gearsim.ensemble(config, members=8, seed=1, device="cpu", out=out, resume=True)
    notes = capsys.readouterr().err
    assert f"note: resume=True: {out} holds no study yet; starting a new one there" in notes, notes
    assert first.report["computed_members"] == 8
    members = (out / "members.csv").read_bytes()
    again = gearsim.ensemble(config, members=8, seed=1, device="cpu", out=out, resume=True, chunk=3)
    notes = capsys.readouterr().err
    assert again.report["computed_members"] == 0 and len(again) == 8
    assert (out / "members.csv").read_bytes() == members
    assert "note: chunk=3 ignored: the study in" in notes, notes
    assert_python_words(notes)


def test_a_locked_study_directory_names_resume_true(tmp_path):
    fcntl = pytest.importorskip("fcntl")
    config, out = small_study(tmp_path), tmp_path / "held"
    out.mkdir()
    with open(out / ".gearsim.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(gearsim.ConfigError) as caught:
            gearsim.ensemble(config, members=8, device="cpu", out=out, progress=False)
    e = str(caught.value)
    assert "is in use by another gearsim" in e and "with resume=True to continue its study" in e, e
    assert_python_words(e)


@pytest.mark.parametrize(
    "argument, value, minimum",
    [("members", -1, 1), ("members", 0, 1), ("members", 2**64, 1), ("seed", -1, 0), ("chunk", -1, 1), ("chunk", 0, 1)],
)
def test_a_whole_number_argument_out_of_range_is_a_config_error_naming_it(tmp_path, argument, value, minimum):
    config = small_study(tmp_path)
    with pytest.raises(gearsim.ConfigError) as caught:
        gearsim.ensemble(config, device="cpu", progress=False, **{argument: value})
    e = str(caught.value)
    assert e.startswith(f"{argument}={value}: {argument} must be a whole number from {minimum} to "), e
    assert caught.value.fix is not None


def test_a_member_number_out_of_range_is_a_config_error(tmp_path):
    _, out = finished_study(tmp_path)
    for bad in (-1, "3", 1.5, None):
        with pytest.raises(gearsim.ConfigError, match=r"^i=.*: i must be a whole number from 0 to "):
            gearsim.member(out, bad)
    with pytest.raises(gearsim.ConfigError, match="members=.2.: members must be a whole number"):
        gearsim.ensemble(small_study(tmp_path), members="2", device="cpu", progress=False)

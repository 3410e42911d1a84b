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

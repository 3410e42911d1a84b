"""gearsim.run against `gearsim run`: equal metrics and trajectories."""

import csv
import json

import numpy as np
import pytest

import gearsim
from conftest import CONFIGS, PAPER_CASES, run_cli


def cli_run(tmp_path, config, *flags):
    metrics = tmp_path / "m.json"
    trajectory = tmp_path / "t.csv"
    run_cli("run", config, "--metrics", metrics, "--trajectory", trajectory, "--quiet", *flags)
    with open(trajectory, newline="") as f:
        rows = list(csv.reader(f))
    return json.loads(metrics.read_text()), rows[0], rows[1:]


@pytest.mark.parametrize("case", PAPER_CASES)
def test_each_paper_case_gives_the_cli_metrics_and_trajectory(tmp_path, case):
    config = CONFIGS / case
    metrics, header, rows = cli_run(tmp_path, config)
    result = gearsim.run(config)
    # json floats are the shortest round-trip form: equality is bit equality
    assert result.metrics == metrics
    assert list(result.trajectory) == header == list(gearsim.TRAJECTORY_COLUMNS)
    assert len(rows) > 1000
    for j, name in enumerate(header):
        column = result.trajectory[name]
        expected = np.array([float(r[j]) for r in rows])
        assert column.shape == expected.shape
        assert np.array_equal(column, expected), name
    assert result.trajectory["side"].dtype == np.int32
    assert result.trajectory["t_s"].dtype == np.float64


def test_f32_and_the_adaptive_reference_match_the_cli(tmp_path):
    config = CONFIGS / "paper_case1_free.toml"
    metrics, _, _ = cli_run(tmp_path, config, "--precision", "f32")
    assert gearsim.run(config, precision="f32").metrics == metrics
    metrics, _, rows = cli_run(tmp_path, config, "--integrator", "adaptive")
    result = gearsim.run(config, integrator="adaptive")
    assert result.metrics == metrics
    assert np.array_equal(result.trajectory["s_m"], np.array([float(r[1]) for r in rows]))


def test_a_dict_config_runs_as_its_file(tmp_path):
    config = CONFIGS / "paper_case2_load.toml"
    as_dict = gearsim.load_config(config)
    assert set(as_dict) >= {"gears", "contact", "load", "simulation"}
    metrics, trajectory = gearsim.run(as_dict)
    assert metrics == gearsim.run(config).metrics
    # a changed dict is a changed run: half the backlash is another result
    as_dict["contact"]["backlash_mm"] = as_dict["contact"]["backlash_mm"] / 2
    assert gearsim.run(as_dict).metrics != metrics


def test_to_pandas_has_the_csv_columns():
    pd = pytest.importorskip("pandas")
    result = gearsim.run(CONFIGS / "paper_case1_free.toml")
    df = result.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == list(gearsim.TRAJECTORY_COLUMNS)
    assert len(df) == len(result.trajectory["t_s"])


def test_info_lists_adapters_and_the_auto_choice():
    info = gearsim.info()
    assert isinstance(info["adapters"], list)
    for a in info["adapters"]:
        assert {"name", "backend", "device_type", "shader_f64"} <= set(a)
    assert info["auto"]["device"] in ("cpu", "gpu")
    assert info["auto"]["reason"]

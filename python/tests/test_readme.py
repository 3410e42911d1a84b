"""The README's Python example runs as written, twice in a row."""

import pytest

from readme_example import block, run_twice


def test_the_readme_names_the_pandas_extra():
    # the example calls to_pandas(): `pip install ./python` alone has no pandas
    assert "./python[pandas]" in block("python-install")


def test_the_readme_example_runs_twice_in_a_row(tmp_path):
    pytest.importorskip("pandas")
    members = tmp_path / "out" / "mc" / "members.csv"
    first, second = run_twice(tmp_path)
    # the second run read the finished study back: the same numbers
    assert first.stdout == second.stdout
    assert members.is_file()

"""Mesa's "error: XDG_RUNTIME_DIR is invalid or not set" lines: none from the
package on a machine without the variable (it sets a private one)."""

import os
import subprocess
import sys

import pytest

PROBE = """
import os, stat, gearsim
info = gearsim.info()
d = os.environ["XDG_RUNTIME_DIR"]
print(len(info["adapters"]), oct(stat.S_IMODE(os.stat(d).st_mode)), d)
"""


def probe(env):
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    adapters, mode, directory = done.stdout.split()
    return done.stderr, int(adapters), mode, directory


def test_info_prints_no_runtime_dir_line_without_the_variable():
    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    stderr, adapters, mode, directory = probe(env)
    if adapters == 0 and os.environ.get("CI") != "true":
        pytest.skip("no adapter: no driver that would print the line")
    assert "XDG_RUNTIME_DIR" not in stderr, stderr
    assert mode == "0o700"
    assert not os.path.exists(directory), "the private directory is removed at exit"


def test_a_runtime_dir_that_is_set_is_left_alone(tmp_path):
    _, _, _, directory = probe(dict(os.environ, XDG_RUNTIME_DIR=str(tmp_path)))
    assert directory == str(tmp_path)

"""The README's Python example as a user meets it: the install line under
``<!-- python-install -->`` and the code under ``<!-- python-example -->``,
the code run twice in a row in a new directory (with the repository's
configs/ there, as in the repository's root).

    python python/tests/readme_example.py install   # prints the install line
    python python/tests/readme_example.py run       # runs the example twice

CI (.ci/run) runs the install line in a fresh virtual environment and then
the example; python/tests/test_readme.py runs it against the installed package.
"""

import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def block(marker: str, readme: Path = REPO / "README.md") -> str:
    """The fenced code block right after ``<!-- marker -->`` in the README."""
    text = readme.read_text()
    tag = f"<!-- {marker} -->\n"
    if tag not in text:
        raise SystemExit(f"{readme}: no {tag.strip()} marker before a code block")
    after = text.split(tag, 1)[1]
    fence, _, rest = after.partition("\n")
    if not fence.startswith("```"):
        raise SystemExit(f"{readme}: {tag.strip()} is not followed by a ``` block")
    return rest.split("\n```", 1)[0] + "\n"


def run_twice(directory: Path, python: str = sys.executable) -> list:
    """Runs the example twice in ``directory`` (configs/ linked in); returns
    the two CompletedProcess; a failed run raises with its output."""
    code = block("python-example")
    (directory / "configs").symlink_to(REPO / "configs", target_is_directory=True)
    runs = []
    for n in (1, 2):
        done = subprocess.run([python, "-c", code], cwd=directory, capture_output=True, text=True, timeout=900)
        if done.returncode != 0:
            raise AssertionError(
                f"the README's Python example failed on run {n} (exit {done.returncode}):\n"
                f"{done.stdout}\n{done.stderr}"
            )
        runs.append(done)
    return runs


def main() -> None:
    what = sys.argv[1] if len(sys.argv) > 1 else ""
    if what == "install":
        print(block("python-install"), end="")
    elif what == "run":
        with tempfile.TemporaryDirectory(prefix="gearsim-readme-") as d:
            for n, done in enumerate(run_twice(Path(d)), 1):
                print(f"run {n}:\n{done.stdout}", end="")
    else:
        raise SystemExit(__doc__)


if __name__ == "__main__":
    main()

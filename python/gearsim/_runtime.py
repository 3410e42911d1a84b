"""A private XDG_RUNTIME_DIR for Mesa's drivers.

Mesa's Vulkan and EGL drivers print "error: XDG_RUNTIME_DIR is invalid or not
set" for every adapter made without one (a headless machine, a container, a
batch job), which reads as gearsim failing. The ``gearsim`` command line
gives itself a private directory; this does the same for the Python process,
once, when the package is imported: before any adapter is made and, in most
programs, before other threads read the environment.
"""

import atexit
import os
import shutil
import tempfile


def private_runtime_dir() -> None:
    """Points XDG_RUNTIME_DIR at a new directory of this process (mode 0700,
    removed at exit) when it is unset or not a directory; one that is set is
    left alone."""
    if os.name != "posix":
        return
    current = os.environ.get("XDG_RUNTIME_DIR")
    if current and os.path.isdir(current):
        return
    directory = tempfile.mkdtemp(prefix="gearsim-runtime-")  # mode 0700
    atexit.register(shutil.rmtree, directory, ignore_errors=True)
    os.environ["XDG_RUNTIME_DIR"] = directory

"""gearsim's exceptions: refusals of bad input and failures of a run."""

from typing import Optional


class ConfigError(ValueError):
    """A config (file or dict), a study or an argument was refused.

    Attributes:
        key: the dotted config key refused (e.g. ``"gears.module_mm"``), or None.
        line: the line of the key in the TOML file (1-based), or None (dicts).
        column: its column (1-based), or None.
        fix: what to change, as gearsim's message says it, or None.
        file: the config file, or None (a dict, or no file involved).
    """

    key: Optional[str] = None
    line: Optional[int] = None
    column: Optional[int] = None
    fix: Optional[str] = None
    file: Optional[str] = None


class RunError(RuntimeError):
    """A run failed (I/O, a study directory); a study keeps its finished members."""


class DeviceError(RunError):
    """No GPU adapter was found, or the device failed."""


__all__ = ["ConfigError", "RunError", "DeviceError"]

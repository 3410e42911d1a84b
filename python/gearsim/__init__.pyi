"""Type stub of the gearsim package (editors complete from it)."""

import os
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

ConfigLike = Union[str, os.PathLike[str], Dict[str, Any]]
TRAJECTORY_COLUMNS: Tuple[str, ...]

class ConfigError(ValueError):
    """A config, a study or an argument was refused."""

    key: Optional[str]
    line: Optional[int]
    column: Optional[int]
    fix: Optional[str]
    file: Optional[str]

class RunError(RuntimeError):
    """A run failed (I/O, a study directory)."""

class DeviceError(RunError):
    """No GPU adapter was found, or the device failed."""

def load_config(path: Union[str, os.PathLike[str]]) -> Dict[str, Any]:
    """Reads and checks a config file; returns it as a dict with the TOML's keys."""

def check_config(config: ConfigLike) -> bool:
    """Checks a config; True for a study config, False for a single run."""

class RunResult:
    """One run's metrics and trajectory; unpacks as (metrics, trajectory)."""

    metrics: Dict[str, Any]
    trajectory: Dict[str, npt.NDArray[Any]]
    device: str
    def __iter__(self) -> Iterator[Any]: ...
    def to_pandas(self) -> Any:
        """The trajectory as a pandas DataFrame."""

def run(
    config: ConfigLike,
    integrator: str = "rk4",
    precision: str = "f64",
    device: str = "cpu",
    *,
    adapter: Optional[str] = None,
    allow_large: bool = False,
) -> RunResult:
    """Simulates one gear pair, as `gearsim run` does."""

class Study:
    """A finished study: members, summary, design tables."""

    members: Dict[str, npt.NDArray[Any]]
    columns: List[str]
    summary: Dict[str, Any]
    sensitivity: Optional[Dict[str, npt.NDArray[Any]]]
    regression: Optional[Dict[str, npt.NDArray[Any]]]
    cells: Optional[Dict[str, npt.NDArray[Any]]]
    analysis: Dict[str, Any]
    out: Optional[Path]
    report: Dict[str, Any]
    def __len__(self) -> int: ...
    def to_pandas(self, table: str = "members") -> Any:
        """members, sensitivity, regression or cells as a pandas DataFrame."""

def ensemble(
    config: ConfigLike,
    members: Optional[int] = None,
    seed: Optional[int] = None,
    device: str = "auto",
    out: Optional[Union[str, os.PathLike[str]]] = None,
    progress: bool = True,
    *,
    precision: Optional[str] = None,
    adapter: Optional[str] = None,
    resume: bool = False,
    overwrite: bool = False,
    chunk: Optional[int] = None,
    allow_large: bool = False,
) -> Study:
    """Runs a Monte-Carlo study, as `gearsim ensemble` does."""

class MemberResult:
    """One member of a study run again."""

    metrics: Optional[Dict[str, Any]]
    status: str
    header: str
    row: str
    recorded_row: Optional[str]
    matches: Optional[bool]
    traced_differs: bool
    values: Dict[str, float]
    backlash_m: float
    device: str
    adapter: str
    precision: str
    config_toml: Optional[str]
    trajectory: Optional[Dict[str, npt.NDArray[Any]]]
    def to_pandas(self) -> Any:
        """The trajectory as a pandas DataFrame."""

def member(study_dir: Union[str, os.PathLike[str]], i: int, trajectory: bool = True) -> MemberResult:
    """Runs member i of a study directory again, as `gearsim member` does."""

def info() -> Dict[str, Any]:
    """The GPU adapters and where device="auto" runs."""

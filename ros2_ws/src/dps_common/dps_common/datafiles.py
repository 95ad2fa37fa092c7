"""Where the suite's data files are: dps_common/config in the source tree, or installed (pure).

``config_path(name)``: the file of that name in the source tree's ``dps_common/config``,
else in ``share/dps_common/config`` of a prefix on AMENT_PREFIX_PATH (a colcon install).
"""
import os
from pathlib import Path

__all__ = ["DEFAULT_VESSEL_FILE", "config_path"]

#: File name of the suite's default vessel (the Northern Clipper; dps_common.vessel).
DEFAULT_VESSEL_FILE = "northern_clipper.yaml"


def config_path(name):
    """Path of data file ``name`` (see the module docstring); ValueError if none exists."""
    here = Path(__file__).resolve().parents[1] / "config" / name
    if here.is_file():
        return here
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        candidate = Path(prefix) / "share" / "dps_common" / "config" / name
        if prefix and candidate.is_file():
            return candidate
    raise ValueError(f"data file {name} not found (dps_common/config in the source tree or "
                     f"share/dps_common/config of AMENT_PREFIX_PATH)")

"""Where the package's data lives, in a source checkout and in an installed layout."""

from __future__ import annotations

from functools import cache
from pathlib import Path

PACKAGE = "uvm_correction"
_SOURCE_ROOT = Path(__file__).resolve().parents[1]


@cache
def config_dir() -> Path:
    """``config/`` of the source tree, else ``share/uvm_correction/config`` of the install."""
    source = _SOURCE_ROOT / "config"
    if source.is_dir():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE)) / "config"
    except (ImportError, LookupError, ValueError):
        return source


def config_file(name: str) -> Path:
    """A file in :func:`config_dir` (absolute paths are returned as they are)."""
    path = Path(name)
    return path if path.is_absolute() else config_dir() / path

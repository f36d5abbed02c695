"""Where the package's shipped files are: the checkout it runs from, or its installed share
directory (``share/mav_replan_ros``: ``config/`` and ``data/``), whatever the working directory."""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "mav_replan_ros"
_PACKAGE_DIR = Path(__file__).resolve().parents[2]  # .../mav_replan_ros (the Python package)


def source_root() -> Path | None:
    """The checkout this module runs from (its package.xml beside ``config/``), or None when the
    package is installed (a colcon install space, a wheel). An editable install runs from here."""
    root = _PACKAGE_DIR.parent
    if (root / "config").is_dir() and (root / "package.xml").is_file() and (root / "setup.py").is_file():
        return root
    return None


def share_dir() -> Path | None:
    """The installed ``share/mav_replan_ros``: first through the ament index on $AMENT_PREFIX_PATH
    (the marker ``share/ament_index/resource_index/packages/mav_replan_ros``, what
    ``ament_index_python.get_package_share_directory`` reads; the core imports no ROS, so it reads
    the index itself), then under ``sys.prefix`` (a plain pip install of a wheel). None if neither."""
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        if (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE).is_file():
            return Path(prefix) / "share" / PACKAGE
    local = Path(sys.prefix) / "share" / PACKAGE
    return local if local.is_dir() else None


def shipped_dir(name: str, in_source: Path) -> Path:
    """The directory ``name`` of the shipped files: ``in_source`` in a checkout, else the share
    directory's (a path that does not exist if the package is neither, so a read of it fails
    with the path named)."""
    if source_root() is not None:
        return in_source
    share = share_dir()
    return (share if share is not None else Path(sys.prefix) / "share" / PACKAGE) / name

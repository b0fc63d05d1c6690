"""Where the project's YAML configs are found: the source checkout, or the installed package's share directory.

``setup.py`` installs ``config/*.yaml`` into ``share/f2c_ros/config`` (an ament_python package's data files).
:func:`config_path` looks, in order, in the checkout's ``config/`` next to the packages (a development tree or an
editable install), then in ``<prefix>/share/f2c_ros/config`` for every prefix of ``AMENT_PREFIX_PATH`` (how
``ament_index`` finds a package's share directory) and for ``sys.prefix`` (a plain pip install). No ROS import.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["PACKAGE", "config_path", "config_search_path"]

PACKAGE = "f2c_ros"
"""The installed package whose share directory holds the configs."""


def config_search_path() -> list[Path]:
    """The directories :func:`config_path` searches, in order."""
    dirs = [Path(__file__).resolve().parent.parent / "config"]
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    for prefix in prefixes:
        d = Path(prefix) / "share" / PACKAGE / "config"
        if d not in dirs:
            dirs.append(d)
    return dirs


def config_path(name: str) -> Path:
    """The first ``<dir>/<name>`` of :func:`config_search_path` that exists; if none does, the checkout's path
    (so the reader's error names the file it wanted)."""
    dirs = config_search_path()
    for d in dirs:
        if (d / name).is_file():
            return d / name
    return dirs[0] / name

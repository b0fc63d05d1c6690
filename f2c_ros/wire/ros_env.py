"""Process environment for ROS 2 nodes, and message classes looked up by type name.

Every node's ``main()`` calls :func:`ensure_ros_env` before ``rclpy.init`` so that a demo started
from a plain shell behaves like one started from ``scripts/env.sh``: DDS discovery stays on this
machine unless the user chose otherwise, and the type-support libraries installed in this Python
environment (the ``ros-jazzy-*`` wheels) are found through the ament index.
"""

from __future__ import annotations

import importlib
import os
import sys
from functools import cache
from typing import Any

__all__ = ["ensure_ros_env", "get_message_class", "split_type_name"]


def ensure_ros_env(environ: dict[str, str] | None = None) -> dict[str, str]:
    """Set the environment variables rclpy needs here, keeping what the user already set.

    * ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to ``LOCALHOST`` (demos must not talk to other
      machines unless asked to).
    * ``AMENT_PREFIX_PATH`` gets ``sys.prefix`` (the venv holding the ROS wheels) appended when it
      is missing, so message type support resolves.

    Args:
        environ: Mapping to update; ``os.environ`` when omitted.

    Returns:
        The updated mapping (for chaining in tests).
    """
    env: Any = os.environ if environ is None else environ
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
        env["AMENT_PREFIX_PATH"] = os.pathsep.join(prefixes)
    return env


def split_type_name(msgtype: str) -> tuple[str, str, str]:
    """Split ``pkg/msg/Name`` (or the ROS 1 style ``pkg/Name``) into its three parts.

    Raises:
        ValueError: The name does not look like a ROS 2 interface type.
    """
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"not a ROS 2 message type name (expected pkg/msg/Name): {msgtype!r}")
    return parts[0], parts[1], parts[2]


@cache
def get_message_class(msgtype: str) -> type:
    """Import the Python class of a ROS 2 message type, e.g. ``sensor_msgs/msg/JointState``.

    Raises:
        ValueError: The type name is malformed.
        ImportError: The interface package is not installed in this Python environment.
    """
    pkg, kind, name = split_type_name(msgtype)
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
    except ImportError as err:
        raise ImportError(
            f"cannot import message type {msgtype!r}: Python package {pkg!r} is not installed "
            f"(install the ros-jazzy-{pkg.replace('_', '-')} wheel)"
        ) from err
    try:
        return getattr(module, name)
    except AttributeError as err:
        raise ImportError(f"package {pkg!r} has no {kind} type {name!r}") from err

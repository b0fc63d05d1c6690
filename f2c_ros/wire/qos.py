"""The rclpy QoS profiles of the scenario contract's QoS names (the names and their validation are the scenario's:
:data:`f2c_ros.scenario.QOS_NAMES`, checked by the scenario loader).

* ``sensor_data``: ``rclpy.qos.qos_profile_sensor_data`` (best effort, keep last 5); a sensor's default.
* ``reliable``: reliable, volatile, keep last 100. Keep-last 10 is not lossless: on the 2-core development machine
  a 30-100 ms stall, seen a few times a minute, dropped messages from ~1k msgs/s; keep-last 100 held 7k msgs/s
  with no loss. The contract's non-sensor topics (observation, the image views' ground-truth frames
  ``topics.camera/<view>``, action, reward, episode, belief, skipped) use it.
* the episode topic's publisher (:func:`episode_qos`): ``reliable``, and transient local, so a late-joining node
  learns the current episode.

rclpy is imported when a profile is asked for, not with this module.
"""
from __future__ import annotations

from typing import Any

from f2c_core.errors import UserError

__all__ = ["PROFILE_NAMES", "UnknownQosError", "episode_qos", "qos_profile"]

PROFILE_NAMES = ("sensor_data", "reliable")
"""The names :func:`qos_profile` knows (the scenario's ``QOS_NAMES``; a test keeps them equal)."""


class UnknownQosError(UserError, ValueError):
    """A QoS name that is not one of :data:`PROFILE_NAMES`."""


def qos_profile(name: str) -> Any:
    """The rclpy ``QoSProfile`` of a QoS name: ``sensor_data`` (best effort, keep last 5) or ``reliable``
    (reliable, volatile, keep last 100).

    Raises:
        UnknownQosError: Another name.
    """
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    if name == "sensor_data":
        return qos_profile_sensor_data
    if name == "reliable":
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE)
    raise UnknownQosError(f"unknown QoS name {name!r}; expected one of {PROFILE_NAMES}")


def episode_qos() -> Any:
    """QoS of the episode topic's publisher: reliable, keep last 100, transient local (late joiners get the
    recent start/end events; volatile subscribers still match)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)

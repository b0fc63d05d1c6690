"""Message type names, the default action names, the rejection reasons and :class:`AdapterError`: pure data (no ROS
import, no scenario import). What each view type carries and how a spec must look for it is its codec's
(:mod:`f2c_ros.wire.codecs`, :mod:`f2c_ros.wire.contract`); :mod:`f2c_ros.wire.adapters` re-exports these names.
"""
from __future__ import annotations

__all__ = ["ACTION_NAMES", "BELIEF", "CLOCK", "EPISODE_EVENT", "FLOAT32_MULTI_ARRAY", "HEADER", "IMAGE", "JOINT_STATE",
           "LASER_SCAN", "REASONS", "TWIST_STAMPED", "VECTOR3_STAMPED", "VIEW_STATE", "AdapterError"]

JOINT_STATE = "sensor_msgs/msg/JointState"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
FLOAT32_MULTI_ARRAY = "std_msgs/msg/Float32MultiArray"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
IMAGE = "sensor_msgs/msg/Image"
VIEW_STATE = "f2c_msgs/msg/ViewState"
"""The project's own view message (``f2c_msgs/msg/ViewState``: header, names, float32 data) for readings no
standard message fits (binary contacts, ...)."""

BELIEF = "f2c_msgs/msg/Belief"
"""The belief topic's type (the belief node publishes it, the policy node reads it)."""
EPISODE_EVENT = "f2c_msgs/msg/EpisodeEvent"
"""The episode topic's type (START / END events of the simulator)."""
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
"""The reward topic's type."""
HEADER = "std_msgs/msg/Header"
"""The skipped topic's type (a sensor's announcement that it sends nothing for a tick)."""
CLOCK = "rosgraph_msgs/msg/Clock"
"""``/clock``'s type."""

ACTION_NAMES = ("hip1", "knee1", "hip2", "knee2")
"""Joint names of the action message by default (BipedalWalker's motor order; a scenario names its own in
``action.names``: :class:`f2c_ros.scenario.ActionSpec`)."""

REASONS = ("wrong_type", "wrong_length", "non_finite", "wrong_names", "wrong_label", "wrong_encoding",
           "wrong_size", "bad_frame_id", "bad_kind", "bad_stamp")
"""The values :attr:`AdapterError.reason` takes."""


class AdapterError(ValueError):
    """A message does not fit its spec (or a spec cannot be adapted).

    Attributes:
        reason: Short machine-readable reason, one of :data:`REASONS`.
    """

    def __init__(self, reason: str, message: str) -> None:
        assert reason in REASONS, reason
        super().__init__(message)
        self.reason = reason

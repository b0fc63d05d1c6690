"""The message types a view can travel in, and the check that a sensor's spec fits its type: pure data and pure
functions over a spec's ``type``, ``field``, ``names`` and ``view`` (no ROS import, no scenario import).

:mod:`f2c_ros.scenario` validates every sensor entry with :func:`check_spec` and fills a missing field with
:func:`default_field`; :mod:`f2c_ros.wire.adapters` converts messages of these types (and re-exports these names).
"""
from __future__ import annotations

from typing import Any

__all__ = ["BELIEF", "ENCODINGS", "EPISODE_EVENT", "FLOAT32_MULTI_ARRAY", "IMAGE", "JOINT_FIELDS", "JOINT_STATE",
           "LASER_SCAN", "REASONS", "SUPPORTED_TYPES", "TWIST_STAMPED", "VIEW_STATE", "AdapterError", "check_spec",
           "default_field", "field_of", "twist_parts"]

JOINT_STATE = "sensor_msgs/msg/JointState"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
FLOAT32_MULTI_ARRAY = "std_msgs/msg/Float32MultiArray"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
IMAGE = "sensor_msgs/msg/Image"
VIEW_STATE = "f2c_msgs/msg/ViewState"
"""The project's own view message (``f2c_msgs/msg/ViewState``: header, names, float32 data) for readings no
standard message fits (binary contacts, ...)."""
SUPPORTED_TYPES = (JOINT_STATE, TWIST_STAMPED, FLOAT32_MULTI_ARRAY, LASER_SCAN, IMAGE, VIEW_STATE)
"""View message types :func:`f2c_ros.wire.adapters.to_msg` / :func:`f2c_ros.wire.adapters.from_msg` handle."""

BELIEF = "f2c_msgs/msg/Belief"
"""The belief topic's type (the belief node publishes it, the policy node reads it)."""
EPISODE_EVENT = "f2c_msgs/msg/EpisodeEvent"
"""The episode topic's type (START / END events of the simulator)."""

REASONS = ("wrong_type", "wrong_length", "non_finite", "wrong_names", "wrong_label", "wrong_encoding",
           "wrong_size", "bad_frame_id", "bad_kind")
"""The values :attr:`AdapterError.reason` takes."""

JOINT_FIELDS = ("position", "velocity", "effort")
ENCODINGS = {"rgb8": 3, "mono8": 1}
"""Image encodings a view may use, and their channels."""


class AdapterError(ValueError):
    """A message does not fit its spec (or a spec cannot be adapted).

    Attributes:
        reason: Short machine-readable reason, one of :data:`REASONS`.
    """

    def __init__(self, reason: str, message: str) -> None:
        assert reason in REASONS, reason
        super().__init__(message)
        self.reason = reason


def twist_parts(field: str) -> list[tuple[str, str]]:
    """``'linear.xy,angular.z'`` -> ``[('linear', 'x'), ('linear', 'y'), ('angular', 'z')]``."""
    parts: list[tuple[str, str]] = []
    for group in field.split(","):
        vec, _, axes = group.strip().partition(".")
        if vec not in ("linear", "angular") or not axes or any(a not in "xyz" for a in axes):
            raise AdapterError("wrong_type", f"TwistStamped field {field!r}: expected e.g. linear.xy, "
                               "angular.z or linear.xyz,angular.xyz")
        parts.extend((vec, a) for a in axes)
    if len(set(parts)) != len(parts):
        raise AdapterError("wrong_type", f"TwistStamped field {field!r} names an axis twice")
    return parts


def default_field(msgtype: str, view: Any) -> str:
    """The field used when a sensor entry gives none (``data``, ``ranges``, the image encoding)."""
    if msgtype in (FLOAT32_MULTI_ARRAY, VIEW_STATE):
        return "data"
    if msgtype == LASER_SCAN:
        return "ranges"
    if msgtype == IMAGE:
        return "rgb8" if tuple(view.shape)[:1] == (3,) else "mono8"
    return ""


def field_of(spec: Any) -> str:
    return spec.field or default_field(spec.type, spec.view)


def check_spec(spec: Any) -> None:
    """Raise :class:`AdapterError` (reason ``wrong_type``) when ``spec`` cannot be adapted: unsupported
    type, a field the type has not, names of the wrong length, an image type for a vector view or back."""
    t, f, view = spec.type, field_of(spec), spec.view
    w = f"sensor {view.name!r}"
    if t not in SUPPORTED_TYPES:
        raise AdapterError("wrong_type", f"{w}: unsupported message type {t!r}; supported: {list(SUPPORTED_TYPES)}")
    if (t == IMAGE) != (view.kind == "image"):
        raise AdapterError("wrong_type", f"{w}: {t} cannot carry a {view.kind} view")
    if t == JOINT_STATE:
        if f not in JOINT_FIELDS:
            raise AdapterError("wrong_type", f"{w}: JointState field must be one of {JOINT_FIELDS}, got {f!r}")
        if len(spec.names) != view.size:
            raise AdapterError("wrong_type", f"{w}: JointState needs {view.size} names, got {list(spec.names)}")
    elif t == TWIST_STAMPED:
        n = len(twist_parts(f))
        if n != view.size:
            raise AdapterError("wrong_type", f"{w}: field {f!r} holds {n} values, the view has {view.size}")
    elif t in (FLOAT32_MULTI_ARRAY, VIEW_STATE):
        if f != "data":
            raise AdapterError("wrong_type", f"{w}: {t.rsplit('/', 1)[-1]} field must be 'data', got {f!r}")
        if spec.names and len(spec.names) != view.size:
            raise AdapterError("wrong_type", f"{w}: {len(spec.names)} names for {view.size} values")
    elif t == LASER_SCAN:
        if f != "ranges":
            raise AdapterError("wrong_type", f"{w}: LaserScan field must be 'ranges', got {f!r}")
    elif t == IMAGE:
        if f not in ENCODINGS:
            raise AdapterError("wrong_type", f"{w}: Image field must be an encoding of {list(ENCODINGS)}, got {f!r}")
        if view.shape[0] != ENCODINGS[f]:
            raise AdapterError("wrong_type", f"{w}: encoding {f} has {ENCODINGS[f]} channels, view shape "
                               f"{list(view.shape)}")

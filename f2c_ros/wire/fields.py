"""The field helpers every codec shares (:mod:`f2c_ros.wire.codecs`, :mod:`f2c_ros.wire.contract`): stamps, headers,
arrays as rclpy takes them, and the checks that turn a bad value into an :class:`AdapterError` with its reason.
Pure functions; message classes are imported when used (no rclpy import with this module).
"""
from __future__ import annotations

import array
import operator
from collections.abc import Sequence
from typing import Any

import numpy as np

from f2c_ros.wire.message_types import AdapterError
from f2c_ros.wire.ros_env import get_message_class

__all__ = ["MAX_STAMP_NS", "NS", "check_stamp_ns", "check_type", "check_vector", "f32_array", "f64_array", "header",
           "ns_to_stamp", "ordered", "stamp_to_ns", "time_to_ns", "uint_field"]

NS = 1_000_000_000
MAX_STAMP_NS = (1 << 31) * NS
"""Stamps a ``builtin_interfaces/Time`` holds for sim time: [0, 2**31 s)."""


# ---------------------------------------------------------------------------------------------- time
def stamp_to_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds (unchecked: :func:`time_to_ns` checks)."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def time_to_ns(sec: int, nanosec: int, what: str) -> int:
    """A received stamp (``sec``, ``nanosec``) in nanoseconds, or :class:`AdapterError` ``bad_stamp`` for a time
    no sender of the service makes: before 0 or ``nanosec`` not below 10**9."""
    if sec < 0 or not 0 <= nanosec < NS:
        raise AdapterError("bad_stamp", f"{what}: stamp {sec} s {nanosec} ns is not a time >= 0 with nanosec < 1e9")
    return sec * NS + nanosec


def check_stamp_ns(stamp_ns: int, what: str) -> int:
    """An outgoing stamp: :class:`AdapterError` ``bad_stamp`` outside [0, 2**31 s)."""
    if not 0 <= stamp_ns < MAX_STAMP_NS:
        raise AdapterError("bad_stamp", f"{what}: stamp {stamp_ns} ns is outside [0, 2**31 s)")
    return stamp_ns


def ns_to_stamp(ns: int) -> Any:
    """Integer nanoseconds (>= 0) -> ``builtin_interfaces/Time``."""
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(int(ns), NS)
    return Time(sec=sec, nanosec=nanosec)


def header(stamp_ns: int, frame_id: str = "") -> Any:
    """``std_msgs/Header`` stamped ``stamp_ns`` with ``frame_id``."""
    from std_msgs.msg import Header

    return Header(stamp=ns_to_stamp(stamp_ns), frame_id=frame_id)


# ---------------------------------------------------------------------------------------------- values
def f32_array(values: Any) -> array.array:
    """A float32 ``array.array`` (what rclpy takes for a float32[] field without converting)."""
    return array.array("f", np.ascontiguousarray(values, dtype=np.float32).reshape(-1).tobytes())


def f64_array(values: Any) -> array.array:
    """A float64 ``array.array`` (a float64[] field)."""
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).reshape(-1).tobytes())


def check_vector(values: Any, size: int, what: str, dtype: Any = np.float32) -> np.ndarray:
    """Validate an outgoing or incoming vector: length ``size``, all finite; returns ``dtype`` (float32)."""
    x = np.asarray(values, dtype=dtype).reshape(-1)
    if x.shape[0] != size:
        raise AdapterError("wrong_length", f"{what}: {x.shape[0]} values, expected {size}")
    if not np.isfinite(x).all():
        bad = np.flatnonzero(~np.isfinite(x)).tolist()
        raise AdapterError("non_finite", f"{what}: NaN/Inf at index {bad}")
    return x


def uint_field(value: Any, bits: int, what: str) -> int:
    """An unsigned integer field's value (``bits`` wide), or :class:`AdapterError` ``wrong_type``."""
    try:
        v = operator.index(value)
    except TypeError:
        raise AdapterError("wrong_type", f"{what}: expected an integer, got {value!r}") from None
    if not 0 <= v < 1 << bits:
        raise AdapterError("wrong_type", f"{what}: {v} is out of the uint{bits} range")
    return v


def check_type(msg: Any, msgtype: str, what: str) -> None:
    """:class:`AdapterError` ``wrong_type`` unless ``msg`` is a ``msgtype`` message."""
    cls = get_message_class(msgtype)
    if not isinstance(msg, cls):
        raise AdapterError("wrong_type", f"{what}: expected {msgtype}, got {type(msg).__name__}")


def ordered(values: np.ndarray, got: Sequence[str], want: Sequence[str], what: str) -> np.ndarray:
    """Values in the order of ``want`` when the message names them (empty names: order as sent)."""
    got = list(got)
    if not got or not want or got == list(want):
        return values
    if sorted(got) != sorted(want) or len(got) != len(values):
        raise AdapterError("wrong_names", f"{what}: names {got}, expected {list(want)}")
    return values[[got.index(n) for n in want]]

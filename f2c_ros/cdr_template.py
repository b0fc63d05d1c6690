"""Messages as serialised CDR bytes, patched into a template: what the sensor nodes and the belief node
publish (views; belief and action).

rclpy's ``Publisher.publish`` converts a Python message into its C form before DDS serialises it; given
``bytes`` it publishes them as they are. A sensor's view message and the action message only ever change
in their stamp and values (names, frame id, layout, LaserScan geometry are fixed), so :class:`CdrTemplate`
serialises the message once and afterwards writes only those bytes. The conversion it saves happens inside
``publish``, on the control loop's critical path.

The bytes are what a stock publisher sends for the message object (``Publisher.publish(msg)``): the
encapsulation header, the fields and CDR's alignment padding (zeros), nothing past the last field.
``serialize_message`` appends trailing bytes (8 for a JointState with names) and leaves the padding
uninitialised; publishing that serialisation as it is put messages on the wire (and into bags) that strict
readers reject ("CDR message size mismatch" in ``rosbags``). So the template is the canonical form of the
serialisation (:func:`f2c_ros.cdr_padding.canonical_bytes`); ``encode`` only overwrites stamp and values,
so every message it makes is canonical too (nothing is added to the per-message path).

The layout is found, not assumed: the template serialises the message with marker values and locates
each value (and the header stamp) in the bytes, then checks that its bytes for random values equal the
canonical serialisation of the message byte for byte and deserialise to exactly what rclpy's own
serialisation deserialises to; a type or layout it cannot pin down gives ``None`` (publish messages then).
"""
from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any

import numpy as np

from f2c_ros import adapters
from f2c_ros.cdr_padding import canonical_bytes
from f2c_ros.scenario import SensorSpec

__all__ = ["CdrTemplate"]

_NS = 1_000_000_000
_STAMPED = (adapters.JOINT_STATE, adapters.TWIST_STAMPED, adapters.LASER_SCAN)
_FLOAT = {adapters.JOINT_STATE: "<f8", adapters.TWIST_STAMPED: "<f8", adapters.LASER_SCAN: "<f4",
          adapters.FLOAT32_MULTI_ARRAY: "<f4"}


def _serialise(build: Callable[[np.ndarray, int], Any], values: np.ndarray, stamp_ns: int) -> bytes:
    """rclpy's serialisation of ``build(values, stamp_ns)`` (trailing bytes, uninitialised padding)."""
    from rclpy.serialization import serialize_message

    return bytes(serialize_message(build(values, stamp_ns)))


def _canonical(build: Callable[[np.ndarray, int], Any], values: np.ndarray, stamp_ns: int) -> bytes | None:
    """What a stock publisher sends for ``build(values, stamp_ns)`` (:func:`~f2c_ros.cdr_padding.canonical_bytes`)."""
    from rclpy.serialization import serialize_message

    msg = build(values, stamp_ns)
    return canonical_bytes(msg, bytes(serialize_message(msg)))


class CdrTemplate:
    """``encode(values, stamp_ns) -> bytes`` equal to serialising the message ``build(values, stamp_ns)`` makes.

    Build with :meth:`for_spec` (a sensor's view message), :meth:`for_action` (the action message) or
    :meth:`for_belief` (the belief message); they give None for what they do not handle (images, unknown
    layouts).
    """

    def __init__(self, template: bytes, stamp_at: int | None, value_at: list[int], dtype: str, size: int,
                 what: str, float64: bool = False, msg_cls: Any = None) -> None:
        self.template = bytes(template)
        """The canonical serialisation the template was made from (marker values, stamp 0): what a stock
        publisher sends for that message."""
        self.msg_cls = msg_cls
        self.stamp_at = stamp_at
        self._buf = bytearray(template)
        self._stamp = struct.Struct("<iI").pack_into if stamp_at is not None else None
        self._stamp_at = stamp_at
        self.dtype = self._dtype = np.dtype(dtype)
        item = self._dtype.itemsize
        # maximal runs of consecutive values: (byte slice, first value, end value); one run per array field
        self._runs: list[tuple[slice, int, int]] = []
        k0 = 0
        for k in range(1, size + 1):
            if k == size or value_at[k] != value_at[k - 1] + item:
                self._runs.append((slice(value_at[k0], value_at[k - 1] + item), k0, k))
                k0 = k
        self._float64 = float64
        self.size = size
        self.end = max(value_at) + item
        """Offset just past the last value."""
        self.what = what

    @classmethod
    def for_spec(cls, spec: SensorSpec) -> CdrTemplate | None:
        """The template of ``adapters.to_msg(spec, ...)``; None when its layout cannot be pinned down."""
        dtype = _FLOAT.get(spec.type)
        if dtype is None:
            return None
        return cls.locate(lambda x, t: adapters.to_msg(spec, x, t), adapters.message_class(spec), dtype,
                          spec.view.size, stamped=spec.type in _STAMPED, what=f"view {spec.view.name!r}")

    @classmethod
    def for_action(cls) -> CdrTemplate | None:
        """The template of :func:`f2c_ros.adapters.action_to_msg` (JointState, ``effort`` float64)."""
        return cls.locate(adapters.action_to_msg, adapters.get_message_class(adapters.JOINT_STATE), "<f8",
                          len(adapters.ACTION_NAMES), stamped=True, what="action")

    @classmethod
    def for_observation(cls, size: int) -> CdrTemplate | None:
        """The template of :func:`f2c_ros.adapters.observation_to_msg` for ``size`` values (JointState without
        names, ``position`` float64)."""
        return cls.locate(adapters.observation_to_msg, adapters.get_message_class(adapters.JOINT_STATE), "<f8",
                          int(size), stamped=True, what="observation")

    @classmethod
    def for_belief(cls, dim: int) -> CdrTemplate | None:
        """The template of :func:`f2c_ros.adapters.belief_to_msg` for a belief of size ``dim``: ``encode`` takes
        ``[mean, variance]`` (2 dim values) and keeps them float64 (the mean as float32 values, like
        ``belief_to_msg``; the variance exactly, so ``log`` of it gives the float32 log-variance back)."""
        D = int(dim)
        return cls.locate(lambda x, t: adapters.belief_to_msg(x[:D], x[D:], t),
                          adapters.get_message_class(adapters.JOINT_STATE), "<f8", 2 * D, stamped=True,
                          what="belief", float64=True)

    @classmethod
    def locate(cls, build: Callable[[np.ndarray, int], Any], msg_cls: Any, dtype: str, n: int, *, stamped: bool,
               what: str, float64: bool = False) -> CdrTemplate | None:
        """Find where the ``n`` values (``dtype``) and, when ``stamped``, the header stamp of ``build(values,
        stamp_ns)`` lie in its CDR bytes, and check the result; None when that fails."""
        if n < 1:
            return None
        try:
            marker = 1000.0 + 1.25 * np.arange(n, dtype=np.float64) + 0.0625     # exact in float32 as well
            base = _canonical(build, marker, 0)          # None: not little-endian plain CDR, or not confirmed
            if base is None:
                return None
            value_at = []
            for k in range(n):
                pattern = np.asarray([marker[k]], dtype).tobytes()
                at = base.find(pattern)
                if at < 0 or base.find(pattern, at + 1) >= 0:
                    return None
                value_at.append(at)
            stamp_at = None
            if stamped:
                if struct.unpack_from("<iI", _serialise(build, marker, 12345 * _NS + 678), 4) != (12345, 678):
                    return None
                stamp_at = 4
            # the canonical serialisation is the template; checked: for other values and stamps its bytes are
            # the canonical serialisation of that message, and read back as rclpy's own serialisation does
            tpl = cls(base, stamp_at, value_at, dtype, n, what, float64, msg_cls)
            from rclpy.serialization import deserialize_message

            rng = np.random.default_rng(0)
            for _ in range(3):
                x = rng.normal(size=n).astype(np.float32)
                stamp = int(rng.integers(0, 2**31 - 1)) * _NS + int(rng.integers(0, _NS))
                data = tpl.encode(x, stamp)
                if data != _canonical(build, x, stamp) or deserialize_message(data, msg_cls) != deserialize_message(
                        _serialise(build, x, stamp), msg_cls):
                    return None
            return tpl
        except Exception:  # noqa: BLE001 - any surprise means: publish messages instead
            return None

    def encode(self, values: Any, stamp_ns: int) -> bytes:
        """The serialised message for ``values`` (validated like ``adapters.to_msg``: float32, unless the template
        was built with ``float64``) stamped ``stamp_ns``.

        Raises:
            AdapterError: wrong length or NaN/Inf.
        """
        x = adapters._vector(values, self.size, self.what, np.float64 if self._float64 else np.float32)
        buf = self._buf
        if self._stamp is not None:
            self._stamp(buf, self._stamp_at, *divmod(int(stamp_ns), _NS))
        dtype = self._dtype
        for where, k0, k1 in self._runs:
            buf[where] = x[k0:k1].astype(dtype).tobytes()
        return bytes(buf)

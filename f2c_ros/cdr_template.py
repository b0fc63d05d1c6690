"""View messages as serialised CDR bytes, patched into a template: what a sensor node publishes.

rclpy's ``Publisher.publish`` converts a Python message into its C form before DDS serialises it; given
``bytes`` it publishes them as they are. A view message of a sensor only ever changes in its stamp and its
values (names, frame id, layout, LaserScan geometry are fixed by the scenario), so :class:`CdrTemplate`
serialises the message once and afterwards writes only those bytes. The conversion it saves happens inside
``publish``, on the path from a sensor's reading to the belief node.

The layout is found, not assumed: the template serialises ``adapters.to_msg`` with marker values and
locates each value (and the header stamp) in the bytes, then checks that its bytes for random readings
deserialise to exactly what rclpy's serialisation of ``to_msg`` deserialises to; a type or layout it
cannot pin down gives ``None`` (publish messages then).
"""
from __future__ import annotations

import struct
from typing import Any

import numpy as np

from f2c_ros import adapters
from f2c_ros.scenario import SensorSpec

__all__ = ["CdrTemplate"]

_NS = 1_000_000_000
_STAMPED = (adapters.JOINT_STATE, adapters.TWIST_STAMPED, adapters.LASER_SCAN)
_FLOAT = {adapters.JOINT_STATE: "<f8", adapters.TWIST_STAMPED: "<f8", adapters.LASER_SCAN: "<f4",
          adapters.FLOAT32_MULTI_ARRAY: "<f4"}


def _serialise(spec: SensorSpec, values: np.ndarray, stamp_ns: int) -> bytes:
    from rclpy.serialization import serialize_message

    return bytes(serialize_message(adapters.to_msg(spec, values, stamp_ns)))


class CdrTemplate:
    """``encode(values, stamp_ns) -> bytes`` equal to serialising ``adapters.to_msg(spec, values, stamp_ns)``.

    Build with :meth:`for_spec` (None for types it does not handle: images, unknown layouts).
    """

    def __init__(self, template: bytes, stamp_at: int | None, value_at: list[int], dtype: str, size: int) -> None:
        self._buf = bytearray(template)
        self._stamp = struct.Struct("<iI").pack_into if stamp_at is not None else None
        self._stamp_at = stamp_at
        self._dtype = np.dtype(dtype)
        item = self._dtype.itemsize
        start = value_at[0]
        self._slice = (slice(start, start + item * size)
                       if value_at == [start + item * k for k in range(size)] else None)
        self._value_at = value_at
        self._pack_one = struct.Struct(dtype.replace("f8", "d").replace("f4", "f")).pack_into
        self.size = size

    @classmethod
    def for_spec(cls, spec: SensorSpec) -> CdrTemplate | None:
        """Locate the stamp and the values of ``spec``'s message in its CDR bytes; None when that fails."""
        t, n = spec.type, spec.view.size
        dtype = _FLOAT.get(t)
        if dtype is None or n < 1:
            return None
        try:
            marker = 1000.0 + 1.25 * np.arange(n, dtype=np.float64) + 0.0625     # exact in float32 as well
            base = _serialise(spec, marker, 0)
            if base[:2] != b"\x00\x01":                                          # CDR little endian only
                return None
            value_at = []
            for k in range(n):
                pattern = np.asarray([marker[k]], dtype).tobytes()
                at = base.find(pattern)
                if at < 0 or base.find(pattern, at + 1) >= 0:
                    return None
                value_at.append(at)
            stamp_at = None
            if t in _STAMPED:
                stamped = _serialise(spec, marker, 12345 * _NS + 678)
                if struct.unpack_from("<iI", stamped, 4) != (12345, 678):
                    return None
                stamp_at = 4
            # the whole serialisation is the template (rclpy leaves alignment padding and a few trailing bytes
            # uninitialised, which readers skip); checked: the bytes read back as the very message to_msg builds
            tpl = cls(base, stamp_at, value_at, dtype, n)
            from rclpy.serialization import deserialize_message

            msg_cls = adapters.message_class(spec)
            rng = np.random.default_rng(0)
            for _ in range(3):
                x = rng.normal(size=n).astype(np.float32)
                stamp = int(rng.integers(0, 2**31 - 1)) * _NS + int(rng.integers(0, _NS))
                if deserialize_message(tpl.encode(x, stamp), msg_cls) != deserialize_message(
                        _serialise(spec, x, stamp), msg_cls):
                    return None
            return tpl
        except Exception:  # noqa: BLE001 - any surprise means: publish messages instead
            return None

    def encode(self, values: Any, stamp_ns: int) -> bytes:
        """The serialised message for ``values`` (validated like ``adapters.to_msg``) stamped ``stamp_ns``.

        Raises:
            AdapterError: wrong length or NaN/Inf.
        """
        x = adapters._vector(values, self.size, "view")
        buf = self._buf
        if self._stamp is not None:
            self._stamp(buf, self._stamp_at, *divmod(int(stamp_ns), _NS))
        if self._slice is not None:
            buf[self._slice] = x.astype(self._dtype).tobytes()
        else:
            for at, v in zip(self._value_at, x.tolist()):
                self._pack_one(buf, at, v)
        return bytes(buf)

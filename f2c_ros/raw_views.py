"""Fast path for view messages that arrive as raw CDR bytes (``create_subscription(..., raw=True)``).

The belief node receives five small view messages per tick. Deserialising each into a Python message and
reading it with :func:`f2c_ros.adapters.from_msg` costs 11-17 us per message here (JointState with five
names: 17 us); most of that is building Python objects (names, header, arrays) that the belief then throws
away. A :class:`RawViewDecoder` instead reads the stamp and the values straight from the bytes, in 2-3 us,
for messages laid out exactly like the ones :func:`~f2c_ros.adapters.to_msg` builds for that sensor (same
frame id, names, array lengths, LaserScan geometry, MultiArray layout): every byte except the stamp and the
values must equal a template serialised from the spec. Anything else (other names or their order, another
frame id, extra fields, truncated or garbage bytes) makes :meth:`RawViewDecoder.decode` return ``None`` and
the caller takes the slow path (deserialise + ``from_msg``), so results and rejection reasons are always
those of ``from_msg``; values go through the same finite/length check.

The template is found by probing, not by hand-written CDR offsets: the spec's canonical message is
serialised with each value changed in turn (and with two stamps), and the bytes that change are the
variable ones.
"""
from __future__ import annotations

import struct
from typing import TYPE_CHECKING

import numpy as np

from f2c_ros import adapters

if TYPE_CHECKING:
    from f2c_ros.scenario import SensorSpec

__all__ = ["RawViewDecoder"]

_VALUE_DTYPES = {adapters.JOINT_STATE: "<f8", adapters.TWIST_STAMPED: "<f8",
                 adapters.FLOAT32_MULTI_ARRAY: "<f4", adapters.LASER_SCAN: "<f4"}
_STAMP = struct.Struct("<iI")      # builtin_interfaces/Time: int32 sec, uint32 nanosec (little-endian CDR)


def _changed(a: bytes, b: bytes) -> list[int]:
    return [i for i, (x, y) in enumerate(zip(a, b)) if x != y]


class RawViewDecoder:
    """Reads ``(values float32 [size], stamp_ns | None)`` from the CDR bytes of one sensor's messages.

    Build it with :meth:`for_spec` (``None`` when the sensor's type has no fast path: images). Then
    :meth:`decode` returns exactly what ``from_msg(spec, deserialize_message(data, cls))`` returns for
    canonical messages, ``None`` for any other message, and raises the same :class:`AdapterError` for
    NaN/Inf values.
    """

    def __init__(self, spec: SensorSpec, size: int, template: bytes, fixed: list[tuple[int, int]],
                 stamp_offset: int | None, value_offset: int, value_stride: int, dtype: str) -> None:
        self.spec, self.size, self.template = spec, size, template
        self._fixed = [(a, b, template[a:b]) for a, b in fixed]
        self._stamp_offset, self._offset, self._stride = stamp_offset, value_offset, value_stride
        self._dtype = np.dtype(dtype)
        self._what = f"view {spec.view.name!r}"

    @classmethod
    def for_spec(cls, spec: SensorSpec) -> RawViewDecoder | None:
        """Probe the spec's message layout; ``None`` for types without a fast path or unusual layouts."""
        from rclpy.serialization import serialize_message

        dtype = _VALUE_DTYPES.get(spec.type)
        if dtype is None or spec.view.kind == "image":
            return None
        n = int(spec.view.size)
        base_values = np.arange(1, n + 1, dtype=np.float32) * 0.25
        t0, t1 = 1_000_000_123, 2_000_000_456

        def ser(values: np.ndarray, stamp: int) -> bytes:
            return bytes(serialize_message(adapters.to_msg(spec, values, stamp)))

        base, restamped = ser(base_values, t0), ser(base_values, t1)
        if len(restamped) != len(base):
            return None
        stamp_offset: int | None = None
        moved = _changed(base, restamped)
        if moved:                                   # headered: the stamp must be the 8 bytes after the encapsulation
            if min(moved) < 4 or max(moved) >= 12:
                return None
            stamp_offset = 4
        width = np.dtype(dtype).itemsize
        starts = []
        for j in range(n):                          # where value j lives: the bytes that move with it alone
            probe = base_values.copy()
            probe[j] = -3.0 - j
            other = ser(probe, t0)
            diff = _changed(base, other)
            if len(other) != len(base) or not diff:
                return None
            lo, hi = min(diff), max(diff)
            start = next((s for s in range(max(0, hi - width + 1), lo + 1)
                          if np.frombuffer(base[s:s + width], dtype)[0] == base_values[j]
                          and np.frombuffer(other[s:s + width], dtype)[0] == probe[j]), None)
            if start is None:
                return None
            starts.append(start)
        stride = starts[1] - starts[0] if n > 1 else width
        if any(b - a != stride for a, b in zip(starts, starts[1:])) or stride < width:
            return None
        variable = set(range(stamp_offset, stamp_offset + 8)) if stamp_offset is not None else set()
        for s in starts:
            variable.update(range(s, s + width))
        fixed, i = [], 0
        while i < len(base):
            if i in variable:
                i += 1
                continue
            j = i
            while j < len(base) and j not in variable:
                j += 1
            fixed.append((i, j))
            i = j
        return cls(spec, n, base, fixed, stamp_offset, starts[0], stride, dtype)

    def decode(self, data: bytes | memoryview) -> tuple[np.ndarray, int | None] | None:
        """``(values, stamp_ns)`` for a canonical message, ``None`` otherwise (use the slow path).

        Raises:
            AdapterError: ``non_finite`` values (as ``from_msg``).
        """
        if len(data) != len(self.template):
            return None
        for a, b, want in self._fixed:
            if data[a:b] != want:
                return None
        raw = np.ndarray((self.size,), self._dtype, buffer=data, offset=self._offset, strides=(self._stride,))
        x = raw.astype(np.float32)
        if not np.isfinite(x).all():
            bad = np.flatnonzero(~np.isfinite(x)).tolist()
            raise adapters.AdapterError("non_finite", f"{self._what}: NaN/Inf at index {bad}")
        if self._stamp_offset is None:
            return x, None
        sec, nanosec = _STAMP.unpack_from(data, self._stamp_offset)
        return x, sec * 1_000_000_000 + nanosec

    def __repr__(self) -> str:
        return (f"RawViewDecoder({self.spec.view.name!r}, {self.size} x {self._dtype} at {self._offset} "
                f"stride {self._stride}, {len(self.template)} bytes)")

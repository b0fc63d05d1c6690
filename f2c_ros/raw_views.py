"""Fast path for messages that arrive as raw CDR bytes (``create_subscription(..., raw=True)``).

The belief node receives five small view messages per tick, and every sensor node the simulator's full
observation. Deserialising each into a Python message and reading it with :func:`f2c_ros.adapters.from_msg`
costs 11-17 us per message here warm (JointState with five names: 17 us) and several times that right after
the process slept; most of it builds Python objects (names, header, arrays) that are thrown away. A
:class:`RawViewDecoder` instead reads the stamp and the values straight from the bytes, in 2-3 us, for
messages laid out exactly like the ones :func:`~f2c_ros.adapters.to_msg` builds for that sensor (same frame
id, names, array lengths, LaserScan geometry, MultiArray layout), or like
:func:`~f2c_ros.adapters.observation_to_msg` (:meth:`RawViewDecoder.for_observation`): every byte except the
stamp, the values and the bytes no reader looks at (alignment padding and trailing bytes, which rclpy leaves
uninitialised, so they differ from one process to the next: :mod:`f2c_ros.cdr_padding`) must equal a
template serialised from the spec. Anything else (other names or their order, another frame id, extra
fields, truncated or garbage bytes) makes :meth:`RawViewDecoder.decode` return ``None`` and the caller takes
the slow path (deserialise + ``from_msg``), so results and rejection reasons are always those of
``from_msg``; values go through the same finite/length check.

The template is found by probing, not by hand-written CDR offsets: the spec's canonical message is
serialised with each value changed in turn (and with two stamps), and the bytes that change are the
variable ones.
"""
from __future__ import annotations

import struct
from typing import TYPE_CHECKING, Any

import numpy as np

from f2c_ros import adapters
from f2c_ros.cdr_padding import ignored_bytes

if TYPE_CHECKING:
    from f2c_ros.scenario import SensorSpec

__all__ = ["RawViewDecoder"]

_VALUE_DTYPES = {adapters.JOINT_STATE: "<f8", adapters.TWIST_STAMPED: "<f8",
                 adapters.FLOAT32_MULTI_ARRAY: "<f4", adapters.LASER_SCAN: "<f4"}
_STAMP = struct.Struct("<iI")      # builtin_interfaces/Time: int32 sec, uint32 nanosec (little-endian CDR)


class RawViewDecoder:
    """Reads ``(values float32 [size], stamp_ns | None)`` from the CDR bytes of one sensor's messages.

    Build it with :meth:`for_spec` (``None`` when the sensor's type has no fast path: images). Then
    :meth:`decode` returns exactly what ``from_msg(spec, deserialize_message(data, cls))`` returns for
    canonical messages, ``None`` for any other message, and raises the same :class:`AdapterError` for
    NaN/Inf values.
    """

    def __init__(self, what: str, size: int, template: bytes, fixed: list[tuple[int, int]],
                 stamp_offset: int | None, runs: list[tuple[int, int, int]], dtype: str,
                 content_end: int | None = None, out_dtype: Any = np.float32) -> None:
        """runs: ``(byte offset, count, stride)`` of the values, in order (one per array field)."""
        self.what, self.size, self.template = what, size, template
        self.content_end = len(template) if content_end is None else int(content_end)
        """Bytes up to the last one a reader uses: a message may be longer (trailing bytes: ``serialize_message``
        adds some, a DDS writer none), never shorter."""
        self._fixed = [(a, b, template[a:b]) for a, b in fixed]
        self._stamp_offset, self._runs = stamp_offset, list(runs)
        self._dtype, self._out = np.dtype(dtype), np.dtype(out_dtype)

    @classmethod
    def for_spec(cls, spec: SensorSpec) -> RawViewDecoder | None:
        """Probe the spec's message layout; ``None`` for types without a fast path or unusual layouts."""
        dtype = _VALUE_DTYPES.get(spec.type)
        if dtype is None or spec.view.kind == "image":
            return None
        return cls.probe(lambda values, stamp: adapters.to_msg(spec, values, stamp), int(spec.view.size), dtype,
                         f"view {spec.view.name!r}")

    @classmethod
    def for_observation(cls, size: int) -> RawViewDecoder | None:
        """The simulator's full observation of ``size`` values as :func:`f2c_ros.adapters.observation_to_msg`
        publishes it (a JointState without names); what the sensor nodes read. ``decode`` then returns what
        ``observation_from_msg(deserialize_message(data, JointState), size)`` returns for such messages."""
        return cls.probe(adapters.observation_to_msg, int(size), "<f8", "observation")

    @classmethod
    def for_belief(cls, dim: int) -> RawViewDecoder | None:
        """The belief message of :func:`f2c_ros.adapters.belief_to_msg` (names s0.., ``position`` = mean,
        ``effort`` = variance): ``decode`` returns the 2 ``dim`` values ``[mean, variance]`` as float64, as
        they were sent (what the policy node reads)."""
        D = int(dim)
        return cls.probe(lambda x, t: adapters.belief_to_msg(x[:D], x[D:], t), 2 * D, "<f8", "belief",
                         out_dtype=np.float64)

    @classmethod
    def probe(cls, build: Any, n: int, dtype: str, what: str, out_dtype: Any = np.float32) -> RawViewDecoder | None:
        """The decoder of the messages ``build(values float32 [n], stamp_ns)`` makes, whose ``n`` values are
        serialised as ``dtype``; ``None`` when their layout has no fast path (values not at a fixed stride, a
        stamp not right after the encapsulation). ``what`` names the messages in errors."""
        from rclpy.serialization import serialize_message

        base_values = np.arange(1, n + 1, dtype=np.float32) * 0.25
        t0, t1 = 1_000_000_123, 2_000_000_456

        def ser(values: np.ndarray, stamp: int) -> bytes:
            return bytes(serialize_message(build(values, stamp)))

        base, restamped = ser(base_values, t0), ser(base_values, t1)
        if len(restamped) != len(base):
            return None
        ignored = ignored_bytes(build(base_values, t0), base)   # padding: uninitialised, differs between processes

        def _changed(a: bytes, b: bytes) -> list[int]:
            return [i for i, (x, y) in enumerate(zip(a, b)) if x != y and i not in ignored]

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
        runs: list[tuple[int, int, int]] = []       # consecutive values at one stride
        k0 = 0
        for k in range(1, n + 1):
            if k == n or (k - k0 > 1 and starts[k] - starts[k - 1] != starts[k0 + 1] - starts[k0]):
                stride = starts[k0 + 1] - starts[k0] if k - k0 > 1 else width
                if stride < width:
                    return None
                runs.append((starts[k0], k - k0, stride))
                k0 = k
        variable = set(range(stamp_offset, stamp_offset + 8)) if stamp_offset is not None else set()
        variable |= ignored                         # never compared
        for s in starts:
            variable.update(range(s, s + width))
        end = len(base)                             # past the last byte a reader uses
        while end - 1 in ignored:
            end -= 1
        fixed, i = [], 0
        while i < end:
            if i in variable:
                i += 1
                continue
            j = i
            while j < end and j not in variable:
                j += 1
            fixed.append((i, j))
            i = j
        return cls(what, n, base, fixed, stamp_offset, runs, dtype, end, out_dtype)

    def decode(self, data: bytes | memoryview) -> tuple[np.ndarray, int | None] | None:
        """``(values, stamp_ns)`` for a canonical message, ``None`` otherwise (use the slow path).

        Raises:
            AdapterError: ``non_finite`` values (as ``from_msg``).
        """
        if len(data) < self.content_end:
            return None
        for a, b, want in self._fixed:
            if data[a:b] != want:
                return None
        parts = [np.ndarray((c,), self._dtype, buffer=data, offset=o, strides=(st,)) for o, c, st in self._runs]
        x = parts[0].astype(self._out) if len(parts) == 1 else np.concatenate(parts).astype(self._out, copy=False)
        if not np.isfinite(x).all():
            bad = np.flatnonzero(~np.isfinite(x)).tolist()
            raise adapters.AdapterError("non_finite", f"{self.what}: NaN/Inf at index {bad}")
        if self._stamp_offset is None:
            return x, None
        sec, nanosec = _STAMP.unpack_from(data, self._stamp_offset)
        return x, sec * 1_000_000_000 + nanosec

    def __repr__(self) -> str:
        runs = ", ".join(f"{c} at {o} stride {st}" for o, c, st in self._runs)
        return f"RawViewDecoder({self.what!r}, {self.size} x {self._dtype}: {runs}; {len(self.template)} bytes)"

"""Fast path for messages that arrive as raw CDR bytes (``create_subscription(..., raw=True)``).

The belief node receives five small view messages per tick, and every sensor node the simulator's full
observation. Deserialising each into a Python message and reading it with its codec's ``from_msg``
costs 11-17 us per message here warm (JointState with five names: 17 us) and several times that right after
the process slept; most of it builds Python objects (names, header, arrays) that are thrown away. A
:class:`RawViewDecoder` instead reads the stamp and the values straight from the bytes, in 2-3 us, for
messages laid out exactly like the ones the codec builds (a view's: same frame id, names, array lengths,
LaserScan geometry, MultiArray layout; the contract's: the observation, the action, the belief,
:mod:`f2c_ros.wire.contract`): every byte except the stamp, the patched fields and the bytes no reader looks
at (alignment padding and trailing bytes, which rclpy leaves uninitialised, so they differ from one process
to the next: :mod:`f2c_ros.wire.cdr_padding`) must equal a template serialised from the spec. Anything else
(other names or their order, another frame id, extra fields, truncated or garbage bytes) makes
:meth:`RawViewDecoder.decode` return ``None`` and the caller takes the slow path (deserialise + ``from_msg``;
:meth:`f2c_ros.wire.codec.MessageCodec.decode` does both), so results and rejection reasons are always those of
``from_msg``; values go through the same finite/length check.

The layout is the one :class:`f2c_ros.wire.cdr_patch.CdrTemplate` (what the codecs encode with) locates and
checks, not hand-written CDR offsets: the stamp and value positions come from there.
"""
from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

import numpy as np

from f2c_ros.wire.cdr_padding import ignored_bytes
from f2c_ros.wire.cdr_patch import CdrTemplate
from f2c_ros.wire.message_types import AdapterError

__all__ = ["RawViewDecoder"]

_STAMP = struct.Struct("<iI")      # builtin_interfaces/Time: int32 sec, uint32 nanosec (little-endian CDR)


class RawViewDecoder:
    """Reads ``(values float32 [size], stamp_ns | None)`` from the CDR bytes of one sensor's messages.

    Build it with :meth:`from_template` (a codec's :attr:`f2c_ros.wire.codec.MessageCodec.decoder`, ``None`` when
    the type has no fast path: images). Then
    :meth:`decode` returns exactly what ``from_msg(deserialize_message(data, cls))`` returns for
    canonical messages, ``None`` for any other message, and raises the same :class:`AdapterError` for
    NaN/Inf values.
    """

    def __init__(self, what: str, size: int, template: bytes, fixed: list[tuple[int, int]],
                 stamp_offset: int | None, runs: list[tuple[int, int, Any]],
                 content_end: int | None = None, out_dtype: Any = np.float32, check_stamp: bool = False) -> None:
        """runs: ``(byte offset, count, dtype)`` of consecutive values, in the order they are returned;
        check_stamp: refuse a stamp before 0 or with ``nanosec`` >= 10**9 (``bad_stamp``, as the contract codecs'
        ``from_msg`` does)."""
        self.what, self.size, self.template = what, size, template
        self.content_end = len(template) if content_end is None else int(content_end)
        """Bytes up to the last one a reader uses: a message may be longer (trailing bytes: ``serialize_message``
        adds some, a DDS writer none), never shorter."""
        self._fixed = [(a, b, template[a:b]) for a, b in fixed]
        self._stamp_offset = stamp_offset
        self._runs = [(int(o), int(c), np.dtype(d)) for o, c, d in runs]
        self._out = np.dtype(out_dtype)
        self._check_stamp = bool(check_stamp)

    @classmethod
    def from_template(cls, tpl: CdrTemplate | None, out_dtype: Any = np.float32,
                      fields: Sequence[str] | None = None, check_stamp: bool = False) -> RawViewDecoder | None:
        """The decoder of the messages ``tpl`` encodes (its layout: stamp and field positions, located and
        checked there); every other byte a reader uses must equal the template's. ``decode`` returns the values
        of ``fields`` (default: the template's first field), concatenated, as ``out_dtype``. ``None`` for
        ``None``."""
        if tpl is None:
            return None
        from rclpy.serialization import deserialize_message

        base = tpl.template
        # padding: zeros in the template (canonical), but a sender that publishes serialize_message's bytes
        # leaves it uninitialised (it differs between processes), so it is not compared
        variable = set(ignored_bytes(deserialize_message(base, tpl.msg_cls), base))
        end = len(base)                             # past the last byte a reader uses (the template has no more)
        while end - 1 in variable:
            end -= 1
        variable |= tpl.patched_bytes()             # the stamp and every patched field
        runs = [r for name in (fields or [tpl.fields[0].name]) for r in tpl.runs(name)]
        size = sum(c for _, c, _ in runs)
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
        return cls(tpl.what, size, base, fixed, tpl.stamp_at, runs, end, out_dtype, check_stamp)

    def matches(self, data: bytes | memoryview) -> bool:
        """Whether ``data`` is laid out like the template: long enough, and every byte a reader uses outside the
        stamp and the patched fields equal to the template's."""
        if len(data) < self.content_end:
            return False
        for a, b, want in self._fixed:
            if data[a:b] != want:
                return False
        return True

    def stamp(self, data: bytes | memoryview) -> tuple[int, int] | None:
        """``(sec, nanosec)`` of a matching message's header stamp (``None``: a headerless type)."""
        return None if self._stamp_offset is None else _STAMP.unpack_from(data, self._stamp_offset)

    def decode(self, data: bytes | memoryview) -> tuple[np.ndarray, int | None] | None:
        """``(values, stamp_ns)`` for a canonical message, ``None`` otherwise (use the slow path).

        Raises:
            AdapterError: ``non_finite`` values (as ``from_msg``); ``bad_stamp`` (a decoder made with
                ``check_stamp``).
        """
        if not self.matches(data):
            return None
        parts = [np.frombuffer(data, d, c, o) for o, c, d in self._runs]
        x = parts[0].astype(self._out) if len(parts) == 1 else np.concatenate(parts).astype(self._out, copy=False)
        if not np.isfinite(x).all():
            bad = np.flatnonzero(~np.isfinite(x)).tolist()
            raise AdapterError("non_finite", f"{self.what}: NaN/Inf at index {bad}")
        if self._stamp_offset is None:
            return x, None
        sec, nanosec = _STAMP.unpack_from(data, self._stamp_offset)
        if self._check_stamp and (sec < 0 or nanosec >= 1_000_000_000):
            raise AdapterError("bad_stamp", f"{self.what}: stamp {sec} s {nanosec} ns is not a time >= 0 with "
                               "nanosec < 1e9")
        return x, sec * 1_000_000_000 + nanosec

    def __repr__(self) -> str:
        runs = ", ".join(f"{c} x {d} at {o}" for o, c, d in self._runs)
        return f"RawViewDecoder({self.what!r}, {self.size} values: {runs}; {len(self.template)} bytes)"

"""Which bytes of a message's CDR serialisation nobody reads (alignment padding, trailing bytes), and the
canonical serialisation: what a DDS writer sends for the message.

rclpy's ``serialize_message`` leaves the padding bytes uninitialised and appends a few trailing bytes past
the last field (8 for a JointState with names), so two processes (or two calls) serialise the same message
to bytes that differ there. :class:`f2c_ros.wire.raw_views.RawViewDecoder` compares the bytes of each received
message with a template; it must skip them, or a sensor process's messages never match the belief node's
template. A stock publisher (``Publisher.publish(msg)``) sends neither: its bytes end with the last field
(strict readers such as ``rosbags`` reject more than 3 bytes past it). :func:`canonical_bytes` turns a
serialisation into those bytes (cut at the last field, padding zeroed); :class:`f2c_ros.wire.cdr_patch.CdrTemplate`
publishes from such a template.

The layout is walked from the message type's own introspection (``SLOT_TYPES``; plain CDR, little endian,
alignment relative to the end of the 4-byte encapsulation header: a value of n bytes starts at a multiple
of n, strings and sequence lengths at a multiple of 4). The result is checked: with every byte it names
overwritten, the bytes must still deserialise to the same message, else nothing is claimed.
"""
from __future__ import annotations

import importlib
from typing import Any

__all__ = ["canonical_bytes", "ignored_bytes", "layout"]

_ENCAPSULATION = 4
_SIZES = {"boolean": 1, "octet": 1, "char": 1, "uint8": 1, "int8": 1, "int16": 2, "uint16": 2, "int32": 4,
          "uint32": 4, "float": 4, "int64": 8, "uint64": 8, "double": 8}


def _message_class(t: Any) -> Any:
    return getattr(importlib.import_module(".".join(t.namespaces)), t.name)


def _walk(msg: Any) -> tuple[set[int], int]:
    """(padding byte offsets, offset just past the last value) of ``msg``'s serialisation."""
    from rosidl_parser import definition as d

    pad: set[int] = set()
    pos = 0                                     # relative to the end of the encapsulation header

    def align(n: int) -> None:
        nonlocal pos
        r = (-pos) % n
        pad.update(range(_ENCAPSULATION + pos, _ENCAPSULATION + pos + r))
        pos += r

    def walk(value: Any, t: Any) -> None:
        nonlocal pos
        if isinstance(t, d.BasicType):
            n = _SIZES[t.typename]
            align(n)
            pos += n
        elif isinstance(t, d.AbstractString):
            align(4)
            pos += 4 + len(value.encode()) + 1  # length, bytes, terminating NUL
        elif isinstance(t, (d.AbstractSequence, d.Array)):
            if isinstance(t, d.AbstractSequence):
                align(4)
                pos += 4                        # element count
            inner = t.value_type
            if isinstance(inner, d.BasicType):
                if len(value):
                    n = _SIZES[inner.typename]
                    align(n)
                    pos += n * len(value)
            else:
                for v in value:
                    walk(v, inner)
        elif isinstance(t, d.NamespacedType):
            cls = _message_class(t)
            for slot, slot_type in zip(cls.__slots__, cls.SLOT_TYPES):
                walk(getattr(value, slot), slot_type)
        else:
            raise TypeError(f"no CDR layout for {t!r}")

    cls = type(msg)
    for slot, slot_type in zip(cls.__slots__, cls.SLOT_TYPES):
        walk(getattr(msg, slot), slot_type)
    return pad, _ENCAPSULATION + pos


def layout(msg: Any) -> tuple[frozenset[int], int]:
    """(padding byte offsets, canonical length) of ``msg``'s CDR serialisation: the length is the 4-byte
    encapsulation header + the fields + CDR's alignment padding between them, what a DDS writer sends (a reader
    in another process may get up to 3 zero bytes more when that is not a multiple of 4: RTPS aligns its DATA
    submessage to 4 bytes, and the reader takes them as payload; strict readers allow those 3).

    Raises:
        TypeError: a field type the walk does not know.
    """
    pad, end = _walk(msg)
    return frozenset(pad), end


def canonical_bytes(msg: Any, data: bytes) -> bytes | None:
    """``data`` (``msg`` serialised, e.g. by ``serialize_message``) as a stock publisher sends it: cut just past
    the last field, alignment padding zeroed. None when that cannot be confirmed (little-endian plain CDR only;
    the result must deserialise to what ``data`` deserialises to)."""
    from rclpy.serialization import deserialize_message

    try:
        if bytes(data[:4]) != b"\x00\x01\x00\x00":
            return None
        pad, end = _walk(msg)
        if end > len(data):
            return None
        buf = bytearray(data[:end])
        for i in pad:
            buf[i] = 0
        out = bytes(buf)
        cls = type(msg)
        if deserialize_message(out, cls) != deserialize_message(bytes(data), cls):
            return None
        return out
    except Exception:  # noqa: BLE001 - not confirmed
        return None


def ignored_bytes(msg: Any, data: bytes) -> frozenset[int]:
    """Offsets in ``data`` (``msg`` serialised) that a reader skips: padding and bytes after the last value.

    Empty when the walk cannot be confirmed (an unknown type, or overwriting those bytes changes what
    ``data`` deserialises to).
    """
    from rclpy.serialization import deserialize_message

    try:
        pad, end = _walk(msg)
        if end > len(data):                     # the walk does not fit these bytes
            return frozenset()
        out = frozenset(pad | set(range(end, len(data))))
        if not out:
            return out
        cls = type(msg)
        ref = deserialize_message(data, cls)
        for filler in (0x00, 0xA5):
            buf = bytearray(data)
            for i in out:
                buf[i] = filler
            if deserialize_message(bytes(buf), cls) != ref:
                return frozenset()
        return out
    except Exception:  # noqa: BLE001 - not confirmed: claim nothing
        return frozenset()

"""Which bytes of a message's CDR serialisation nobody reads: alignment padding and trailing bytes.

rclpy's ``serialize_message`` leaves those bytes uninitialised, so two processes (or two calls) serialise
the same message to bytes that differ there. :class:`f2c_ros.raw_views.RawViewDecoder` compares the bytes
of each received message with a template; it must skip them, or a sensor process's messages never match
the belief node's template.

The layout is walked from the message type's own introspection (``SLOT_TYPES``; plain CDR, little endian,
alignment relative to the end of the 4-byte encapsulation header: a value of n bytes starts at a multiple
of n, strings and sequence lengths at a multiple of 4). The result is checked: with every byte it names
overwritten, the bytes must still deserialise to the same message, else nothing is claimed.
"""
from __future__ import annotations

import importlib
from typing import Any

__all__ = ["ignored_bytes"]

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

"""Messages as serialised CDR bytes, patched into a template: how the codecs encode (views:
:attr:`f2c_ros.wire.codec.ViewCodec.template`; the belief and the action: :mod:`f2c_ros.wire.contract`) and what
their raw decoders compare against (:mod:`f2c_ros.wire.raw_views`).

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
serialisation (:func:`f2c_ros.wire.cdr_padding.canonical_bytes`); ``encode`` only overwrites stamp and values,
so every message it makes is canonical too (nothing is added to the per-message path).

A template patches one or more fields (:class:`TemplateField`), each an array or a scalar of its own dtype:
a view's or the action's values (one field), or the belief's ``tick`` (uint64), ``episode`` (uint32), ``mean``
(float32), ``variance`` (float64) and ``fused`` (bool per view) (:class:`f2c_ros.wire.contract.BeliefCodec`).

The layout is found, not assumed: the template serialises the message with marker values (numbers no other
byte of the message holds; a bool field: one flag set at a time against all clear) and locates each value (and
the header stamp) in the bytes, then checks that its bytes for random values of every field equal the
canonical serialisation of the message byte for byte and deserialise to exactly what rclpy's own
serialisation deserialises to; a type or layout it cannot pin down gives ``None`` (publish messages then).
"""
from __future__ import annotations

import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from f2c_ros.wire.cdr_padding import canonical_bytes
from f2c_ros.wire.fields import uint_field
from f2c_ros.wire.message_types import AdapterError

__all__ = ["CdrTemplate", "TemplateField"]

_NS = 1_000_000_000
_UINT = {"<u4": (struct.Struct("<I"), 32, 0x5EED_1357), "<u8": (struct.Struct("<Q"), 64, 0x5EED_F2C0_2468_ACE1)}
"""uint fields: (packer, bits, marker base): markers no float, length or string byte run of a message matches."""

Values = Mapping[str, Any]
Build = Callable[[Values, int], Any]


@dataclass(frozen=True)
class TemplateField:
    """A field a template patches.

    Attributes:
        name: Its name (the key of the values handed to the message builder).
        dtype: Its CDR type as a little-endian numpy dtype: ``<f4``, ``<f8`` (an array of ``size`` floats),
            ``<u4``, ``<u8`` (a scalar; ``size`` 1) or ``?`` (an array of ``size`` bools).
        size: Number of values.
        exact: Float fields: validate and write the values as float64 (the belief's variance); otherwise they are
            validated as float32, as the codecs cast them (a JointState's float64 field holds float32 values).
    """

    name: str
    dtype: str
    size: int
    exact: bool = False

    @property
    def kind(self) -> str:
        """``float``, ``uint`` or ``bool``."""
        return {"f": "float", "u": "uint", "b": "bool"}[np.dtype(self.dtype).kind]

    def marker(self, j: int) -> Any:
        """Marker values of field number ``j`` (floats: exact in float32; uints: a number no float matches)."""
        if self.kind == "float":
            return 1000.0 * (j + 1) + 1.25 * np.arange(self.size, dtype=np.float64) + 0.0625
        if self.kind == "uint":
            return _UINT[self.dtype][2] + j
        return np.zeros(self.size, bool)

    def sample(self, rng: np.random.Generator) -> Any:
        """Random values (the checks of :meth:`CdrTemplate.locate_fields`)."""
        if self.kind == "float":
            x = rng.normal(size=self.size)
            return x if self.exact else x.astype(np.float32)
        if self.kind == "uint":
            return int(rng.integers(0, 1 << _UINT[self.dtype][1], dtype=np.uint64))
        return rng.random(self.size) < 0.5


class _Patch:
    """Where one field lies in the template, and how to write it."""

    def __init__(self, f: TemplateField, at: list[int], what: str) -> None:
        self.field, self.name, self.size, self.kind = f, f.name, f.size, f.kind
        self.dtype = np.dtype(f.dtype)
        self.what = f"{what} {f.name}" if what != f.name else what
        item = self.dtype.itemsize
        # maximal runs of consecutive values: (byte slice, first value, end value)
        self.runs: list[tuple[slice, int, int]] = []
        k0 = 0
        for k in range(1, len(at) + 1):
            if k == len(at) or at[k] != at[k - 1] + item:
                self.runs.append((slice(at[k0], at[k - 1] + item), k0, k))
                k0 = k
        self.at = at[0] if at else None
        self.end = at[-1] + item if at else 0
        self.check = np.float64 if f.exact else np.float32
        if self.kind == "uint":
            self.pack, self.bits = _UINT[f.dtype][0].pack_into, _UINT[f.dtype][1]

    def bind(self, buf: bytearray) -> None:
        """Write through numpy views of ``buf`` (the template's buffer): one cast-and-copy per run, no temporary."""
        self._views = [(np.frombuffer(buf, self.dtype, k1 - k0, where.start), k0, k1) for where, k0, k1 in self.runs]
        self._one = self._views[0][0] if len(self._views) == 1 else None

    def write(self, buf: bytearray, value: Any) -> None:
        """Validate ``value`` (as the codecs do) and write it into ``buf`` (the bound buffer).

        Raises:
            AdapterError: wrong length, NaN/Inf (floats: after the cast to float32, or float64 for an exact
                field), not an unsigned integer of the field's width (uints).
        """
        if self.kind == "uint":
            self.pack(buf, self.at, uint_field(value, self.bits, self.what))
            return
        x = np.asarray(value, dtype=self.check if self.kind == "float" else bool)
        if x.ndim != 1:
            x = x.reshape(-1)
        if x.shape[0] != self.size:
            unit = "values" if self.kind == "float" else "flags"
            raise AdapterError("wrong_length", f"{self.what}: {x.shape[0]} {unit}, expected {self.size}")
        if self.kind == "float" and not np.isfinite(x).all():
            bad = np.flatnonzero(~np.isfinite(x)).tolist()
            raise AdapterError("non_finite", f"{self.what}: NaN/Inf at index {bad}")
        if self._one is not None:
            self._one[:] = x                      # the cast to the wire dtype (float32 values stay exact in f8)
        else:
            for view, k0, k1 in self._views:
                view[:] = x[k0:k1]


def _serialise(build: Build, values: Values, stamp_ns: int) -> bytes:
    """rclpy's serialisation of ``build(values, stamp_ns)`` (trailing bytes, uninitialised padding)."""
    from rclpy.serialization import serialize_message

    return bytes(serialize_message(build(values, stamp_ns)))


def _canonical(build: Build, values: Values, stamp_ns: int) -> bytes | None:
    """What a stock publisher sends for ``build(values, stamp_ns)``
    (:func:`~f2c_ros.wire.cdr_padding.canonical_bytes`)."""
    from rclpy.serialization import serialize_message

    msg = build(values, stamp_ns)
    return canonical_bytes(msg, bytes(serialize_message(msg)))


class CdrTemplate:
    """Serialised messages of one layout, patched: ``encode(values, stamp_ns)`` (a template of one field) or
    ``encode_fields(stamp_ns, *values)`` (one value per field, in field order) returns the bytes of serialising
    the message the template's builder makes from those values.

    Build with :meth:`locate` (a message of one patched array: a view's, the action's, the observation's; built by
    its codec's ``to_msg``) or :meth:`locate_fields` (several: the belief's); they give None for what they do not
    handle (unknown layouts). A codec's ``template`` is the one to use (:mod:`f2c_ros.wire.codec`).
    """

    def __init__(self, template: bytes, stamp_at: int | None, patches: Sequence[_Patch], what: str,
                 msg_cls: Any = None) -> None:
        self.template = bytes(template)
        """The canonical serialisation the template was made from (marker values, stamp 0): what a stock
        publisher sends for that message."""
        self.msg_cls = msg_cls
        self.stamp_at = stamp_at
        self._buf = bytearray(template)
        self._stamp = struct.Struct("<iI").pack_into if stamp_at is not None else None
        self._patches = list(patches)
        for p in self._patches:
            p.bind(self._buf)
        self.fields = [p.field for p in self._patches]
        """The patched fields, in the order :meth:`encode_fields` takes their values."""
        first = self._patches[0]
        self.dtype = first.dtype
        """The first field's CDR dtype (the only field of a view's, the action's or the observation's template)."""
        self.size = first.size
        """Values of the first field."""
        self._runs = first.runs
        self.end = max(p.end for p in self._patches)
        """Offset just past the last patched value."""
        self.what = what

    def runs(self, name: str) -> list[tuple[int, int, np.dtype]]:
        """``(byte offset, count, dtype)`` of the runs of consecutive values of field ``name``."""
        p = next(p for p in self._patches if p.name == name)
        return [(where.start, k1 - k0, p.dtype) for where, k0, k1 in p.runs]

    def patched_bytes(self) -> set[int]:
        """Offsets of every byte the template writes (stamp and fields)."""
        out = set() if self.stamp_at is None else set(range(self.stamp_at, self.stamp_at + 8))
        for p in self._patches:
            for where, _, _ in p.runs:
                out.update(range(where.start, where.stop))
        return out

    @classmethod
    def locate(cls, build: Callable[[np.ndarray, int], Any], msg_cls: Any, dtype: str, n: int, *, stamped: bool,
               what: str) -> CdrTemplate | None:
        """:meth:`locate_fields` for a message of one patched array, ``n`` values of ``dtype`` validated as float32
        (``build(values, stamp_ns)``); None when that fails."""
        if n < 1:
            return None
        return cls.locate_fields(lambda v, t: build(v["values"], t), msg_cls, [TemplateField("values", dtype, n)],
                                 stamped=stamped, what=what)

    @classmethod
    def locate_fields(cls, build: Build, msg_cls: Any, fields: Sequence[TemplateField], *, stamped: bool,
                      what: str) -> CdrTemplate | None:
        """Find where the values of ``fields`` and, when ``stamped``, the header stamp of ``build(values, stamp_ns)``
        (``values``: field name -> value) lie in its CDR bytes, and check the result; None when that fails."""
        fields = list(fields)
        if not fields or any(f.size < 0 or (f.kind == "uint" and f.size != 1) for f in fields) \
                or len({f.name for f in fields}) != len(fields) or sum(f.size for f in fields) < 1:
            return None
        try:
            marker = {f.name: f.marker(j) for j, f in enumerate(fields)}
            base = _canonical(build, marker, 0)          # None: not little-endian plain CDR, or not confirmed
            if base is None:
                return None
            patches = []
            for f in fields:
                at = []
                if f.kind == "bool":                     # one flag set at a time: the one byte that changes
                    for k in range(f.size):
                        flags = np.zeros(f.size, bool)
                        flags[k] = True
                        other = _canonical(build, {**marker, f.name: flags}, 0)
                        if other is None or len(other) != len(base):
                            return None
                        diff = [i for i in range(len(base)) if base[i] != other[i]]
                        if len(diff) != 1 or (base[diff[0]], other[diff[0]]) != (0, 1):
                            return None
                        at.append(diff[0])
                else:
                    values = np.atleast_1d(np.asarray(marker[f.name], np.float64 if f.kind == "float" else None))
                    for k in range(f.size):
                        pattern = np.asarray([values[k]], f.dtype).tobytes()
                        i = base.find(pattern)
                        if i < 0 or base.find(pattern, i + 1) >= 0:
                            return None
                        at.append(i)
                patches.append(_Patch(f, at, what if len(fields) == 1 else f"{what} {f.name}"))
            stamp_at = None
            if stamped:
                if struct.unpack_from("<iI", _serialise(build, marker, 12345 * _NS + 678), 4) != (12345, 678):
                    return None
                stamp_at = 4
            # the canonical serialisation is the template; checked: for other values and stamps its bytes are
            # the canonical serialisation of that message, and read back as rclpy's own serialisation does
            tpl = cls(base, stamp_at, patches, what, msg_cls)
            from rclpy.serialization import deserialize_message

            rng = np.random.default_rng(0)
            for _ in range(3):
                values = {f.name: f.sample(rng) for f in fields}
                stamp = int(rng.integers(0, 2**31 - 1)) * _NS + int(rng.integers(0, _NS))
                data = tpl.encode_fields(stamp, *(values[f.name] for f in fields))
                if data != _canonical(build, values, stamp) or deserialize_message(data, msg_cls) != \
                        deserialize_message(_serialise(build, values, stamp), msg_cls):
                    return None
            return tpl
        except Exception:  # noqa: BLE001 - any surprise means: publish messages instead
            return None

    def encode(self, values: Any, stamp_ns: int) -> bytes:
        """The serialised message for ``values`` (the template's one field; validated like the message builder:
        float32) stamped ``stamp_ns``.

        Raises:
            AdapterError: wrong length or NaN/Inf.
            TypeError: a template of several fields (use :meth:`encode_fields`).
        """
        if len(self._patches) != 1:
            raise TypeError(f"{self.what}: a template of {[f.name for f in self.fields]}: use encode_fields")
        buf = self._buf
        if self._stamp is not None:
            self._stamp(buf, self.stamp_at, *divmod(int(stamp_ns), _NS))
        self._patches[0].write(buf, values)
        return bytes(buf)

    def encode_fields(self, stamp_ns: int, *values: Any) -> bytes:
        """The serialised message stamped ``stamp_ns`` with one value per field (:attr:`fields`, in order),
        each validated like the codec's to_msg validates it.

        Raises:
            AdapterError: wrong length, NaN/Inf, an integer out of its field's range.
            TypeError: not one value per field.
        """
        if len(values) != len(self._patches):
            raise TypeError(f"{self.what}: {len(values)} values for the fields {[f.name for f in self.fields]}")
        buf = self._buf
        if self._stamp is not None:
            self._stamp(buf, self.stamp_at, *divmod(int(stamp_ns), _NS))
        for patch, value in zip(self._patches, values):
            patch.write(buf, value)
        return bytes(buf)

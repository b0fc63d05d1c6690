"""One codec per message type: everything the service knows about a message it sends or receives.

:class:`MessageCodec` is the interface every codec has:

* message <-> values (``to_msg``, :meth:`MessageCodec.from_msg`: values and the stamp, ``None`` for a headerless
  type);
* the wire: ``encode`` (values + stamp -> what ``Publisher.publish`` takes: the canonical CDR bytes patched into a
  :class:`~f2c_ros.wire.cdr_patch.CdrTemplate` (:attr:`MessageCodec.template`) when the type's layout can be
  pinned down, else the message object) and :meth:`MessageCodec.decode` (raw CDR bytes or a message object ->
  ``(values, stamp, checked)``: a :class:`~f2c_ros.wire.raw_views.RawViewDecoder` (:attr:`MessageCodec.decoder`)
  reads canonical messages straight from the bytes, any other is deserialised and read by ``from_msg``). The
  fallbacks are counted (:attr:`MessageCodec.slow_encodes`, :attr:`MessageCodec.slow_decodes`), so callers never
  branch on fast or slow; rejections are counted by reason (:attr:`MessageCodec.rejected`). Ask
  :attr:`MessageCodec.encodes_raw` / :attr:`MessageCodec.decodes_raw` at start-up (that builds the fast paths, so
  no message pays for it) and subscribe raw when the codec decodes raw.

Two families implement it:

* :class:`ViewCodec`, one subclass per view message type (one module per type under :mod:`f2c_ros.wire.codecs`,
  registered by type): also the spec check (:meth:`ViewCodec.check_spec`: the field, the names) and the default
  field (:meth:`ViewCodec.default_field`), used by :mod:`f2c_ros.scenario` through
  :func:`f2c_ros.wire.codecs.check_spec`; values are float32 ``[size]`` for vectors, uint8 ``[C, H, W]`` for
  images. A subclass sets :attr:`ViewCodec.type` (which registers it, :meth:`ViewCodec.__init_subclass__`),
  :attr:`MessageCodec.stamped`, :attr:`ViewCodec.wire_dtype` (the CDR dtype of the values in the message: the
  template fast path; ``None``: none) and, for images, :attr:`ViewCodec.view_kind`, and implements
  :meth:`check_field`, :meth:`to_msg` and :meth:`from_msg`. :func:`f2c_ros.wire.codecs.codec_for` gives the codec
  of a sensor spec.
* the codecs of the contract's other topics, one module per role under :mod:`f2c_ros.wire.contract` (action,
  belief, observation, episode, reward, skipped, clock; not registered: the action and the observation share
  the JointState type with a view type).

A codec takes the few fields it needs of a spec (:class:`SensorSpecLike` for a view: ``view``, ``type``,
``field``, ``names``), never the scenario's classes: the scenario imports the codecs, not the reverse.
"""
from __future__ import annotations

from functools import cached_property
from typing import Any, ClassVar, Protocol

from f2c_core.views import ViewSpec
from f2c_ros.wire.cdr_patch import CdrTemplate
from f2c_ros.wire.fields import MAX_STAMP_NS, check_type
from f2c_ros.wire.message_types import AdapterError
from f2c_ros.wire.raw_views import RawViewDecoder
from f2c_ros.wire.ros_env import get_message_class

__all__ = ["REGISTRY", "MessageCodec", "SensorSpecLike", "ViewCodec", "check_data_field"]

_RAW = (bytes, bytearray, memoryview)

REGISTRY: dict[str, type[ViewCodec]] = {}
"""Message type -> its view codec class; filled by the subclasses as they are defined (the modules of
:mod:`f2c_ros.wire.codecs`, all imported by that package)."""


class SensorSpecLike(Protocol):
    """What a view codec reads of a sensor spec (:class:`f2c_ros.scenario.SensorSpec` has it)."""

    @property
    def view(self) -> ViewSpec: ...
    @property
    def type(self) -> str: ...
    @property
    def field(self) -> str: ...
    @property
    def names(self) -> tuple[str, ...]: ...


class MessageCodec:
    """The codec interface (module docstring): counters, the fast paths and the generic :meth:`decode`.

    Args:
        what: How messages are named in errors (``view 'lidar'``, ``action``, ``belief``).
        fast: Use the fast paths (template encoding, raw decoding); False: always build / deserialise messages.

    A subclass sets :attr:`type` and implements ``to_msg``, :meth:`from_msg` and ``encode`` (each with the
    signature its messages need: a view's ``encode(values, stamp_ns)``, the belief's ``encode(mean, variance,
    stamp_ns, tick=, episode=, fused=)``), and, where the type has a fast path, :meth:`_make_template` (and
    :meth:`_make_decoder` when the raw read differs from the template's first field as float32).
    """

    type: ClassVar[str] = ""
    """The message type, ``pkg/msg/Name``."""
    stamped: ClassVar[bool] = True
    """Whether the message carries a time (a header stamp; the clock's time); a headerless type's values decode
    with stamp ``None``."""

    def __init__(self, what: str, *, fast: bool = True) -> None:
        self.what = what
        self.fast = bool(fast)
        self.slow_encodes = 0
        """Encodes that built a message (no template: an image, ``fast`` off, a layout not pinned down, a type
        without a fast path)."""
        self.slow_decodes = 0
        """Raw messages that missed the fast path (deserialised and read by :meth:`from_msg`)."""
        self.rejected: dict[str, int] = {}
        """Encodes and decodes refused, by :class:`AdapterError` reason."""

    @property
    def message_class(self) -> type:
        """The Python message class of the type."""
        return get_message_class(self.type)

    # ------------------------------------------------------------------ message <-> values
    def from_msg(self, msg: Any) -> tuple[Any, int | None]:
        """``(values, stamp_ns)`` of a message (``stamp_ns`` None for a headerless type).

        Raises:
            AdapterError: the message does not fit (the reason says how).
        """
        raise NotImplementedError

    def _check_type(self, msg: Any) -> None:
        check_type(msg, self.type, self.what)

    # ------------------------------------------------------------------ the fast paths
    def _make_template(self) -> CdrTemplate | None:
        """The template :meth:`encode` patches (``None``: the type has none; messages are built)."""
        return None

    def _make_decoder(self, template: CdrTemplate | None) -> RawViewDecoder | None:
        """The raw decoder of the messages ``template`` encodes (its first field, float32)."""
        return RawViewDecoder.from_template(template)

    @cached_property
    def template(self) -> CdrTemplate | None:
        """The template ``encode`` patches (``None``: messages are built)."""
        return self._make_template() if self.fast else None

    @cached_property
    def decoder(self) -> RawViewDecoder | None:
        """The raw decoder :meth:`decode` tries first (``None``: raw messages are deserialised)."""
        return self._make_decoder(self.template) if self.fast else None

    @property
    def encodes_raw(self) -> bool:
        """Whether ``encode`` returns CDR bytes (else message objects)."""
        return self.template is not None

    @property
    def decodes_raw(self) -> bool:
        """Whether :meth:`decode` reads canonical raw messages without deserialising them: subscribe raw then."""
        return self.decoder is not None

    # ------------------------------------------------------------------ the wire
    def _reject(self, err: AdapterError) -> None:
        self.rejected[err.reason] = self.rejected.get(err.reason, 0) + 1

    def _check_stamp(self, stamp_ns: int) -> None:
        """An outgoing stamp: ``bad_stamp`` outside [0, 2**31 s) (what a ``builtin_interfaces/Time`` holds)."""
        if not 0 <= stamp_ns < MAX_STAMP_NS:
            raise AdapterError("bad_stamp", f"{self.what}: stamp {stamp_ns} ns is outside [0, 2**31 s)")

    def _decode_raw(self, data: Any) -> tuple[Any, int | None] | None:
        """The fast read of raw bytes: ``(values, stamp)``, or ``None`` for a message it does not read."""
        dec = self.decoder
        return None if dec is None else dec.decode(data)

    def _learn(self, msg: Any, values: Any) -> None:
        """Called after a raw message was deserialised and read: a codec whose layout is learnt from the stream
        (the observation's size, the belief's) builds its fast path for it here."""

    def decode(self, data: Any) -> tuple[Any, int | None, bool]:
        """``(values, stamp_ns, checked)`` of a received message, raw CDR bytes or a message object. ``checked``:
        the raw decoder read it (a canonical message: finite values of the expected size); otherwise it was
        deserialised (raw bytes: counted in :attr:`slow_decodes`) and read by :meth:`from_msg`.

        Raises:
            AdapterError: as :meth:`from_msg` (``non_finite`` from the fast path too).
            Exception: bytes rclpy cannot deserialise.
        """
        try:
            if type(data) is bytes or isinstance(data, _RAW):
                fast = self._decode_raw(data)
                if fast is not None:
                    return fast[0], fast[1], True
                from rclpy.serialization import deserialize_message

                self.slow_decodes += 1
                msg = deserialize_message(data, self.message_class)
                values, stamp = self.from_msg(msg)
                self._learn(msg, values)
                return values, stamp, False
            values, stamp = self.from_msg(data)
            return values, stamp, False
        except AdapterError as err:
            self._reject(err)
            raise

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.what}, {self.type})"


class ViewCodec(MessageCodec):
    """The codec of one sensor's view messages (``spec.type``), built by
    :func:`f2c_ros.wire.codecs.codec_for`.

    Args:
        spec: The sensor spec (checked by the scenario loader: :meth:`check_spec`).
        fast: Use the fast paths (template encoding, raw decoding); False: always build / deserialise messages.

    The fast paths are built on first use (:attr:`template`, :attr:`decoder`; :attr:`encodes_raw` and
    :attr:`decodes_raw` build them): a node asks at start-up, so no message pays for it.
    """

    wire_dtype: ClassVar[str | None] = None
    """The values' CDR dtype in the message (``<f4``, ``<f8``): they are patched into a template; ``None``: no
    template (the message is built for every encode)."""
    view_kind: ClassVar[str] = "vector"
    """``vector`` (any non-image view) or ``image``: the views the type can carry."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.type:
            if cls.type in REGISTRY:
                raise TypeError(f"{cls.__name__}: {cls.type} already has the codec {REGISTRY[cls.type].__name__}")
            REGISTRY[cls.type] = cls

    def __init__(self, spec: SensorSpecLike, *, fast: bool = True) -> None:
        super().__init__(f"view {spec.view.name!r}", fast=fast)
        self.spec = spec
        self.view = spec.view
        self.names = tuple(spec.names)
        self.field = spec.field or self.default_field(spec.view)

    # ------------------------------------------------------------------ the type (class level)
    @classmethod
    def default_field(cls, view: Any) -> str:
        """The field used when a sensor entry gives none."""
        return ""

    @classmethod
    def check_spec(cls, spec: Any) -> None:
        """Raise :class:`AdapterError` (``wrong_type``) when ``spec`` cannot travel in this type: a view kind the
        type cannot carry, a field it has not, names of the wrong length."""
        view = spec.view
        if (cls.view_kind == "image") != (view.kind == "image"):
            raise AdapterError("wrong_type", f"sensor {view.name!r}: {cls.type} cannot carry a {view.kind} view")
        cls.check_field(spec, spec.field or cls.default_field(view), f"sensor {view.name!r}")

    @classmethod
    def check_field(cls, spec: Any, field: str, what: str) -> None:
        """The type's own checks of ``field`` (and the names) for ``spec``; ``what`` starts the message."""

    # ------------------------------------------------------------------ message <-> values
    def to_msg(self, values: Any, stamp_ns: int) -> Any:
        """The view message holding ``values``, stamped ``stamp_ns`` where the type has a header (header
        ``frame_id`` = the view name).

        Raises:
            AdapterError: wrong length or size, NaN/Inf values.
        """
        raise NotImplementedError

    def from_msg(self, msg: Any) -> tuple[Any, int | None]:
        """``(values, stamp_ns)`` of a view message (``stamp_ns`` None for a headerless type).

        Raises:
            AdapterError: wrong type, length, names, label, encoding or size, or NaN/Inf values.
        """
        raise NotImplementedError

    # ------------------------------------------------------------------ the wire
    def _make_template(self) -> CdrTemplate | None:
        if self.wire_dtype is None:
            return None
        return CdrTemplate.locate(self.to_msg, self.message_class, self.wire_dtype, self.view.size,
                                  stamped=self.stamped, what=self.what)

    def encode(self, values: Any, stamp_ns: int) -> Any:
        """What to publish for ``values`` stamped ``stamp_ns``: the canonical CDR bytes of :meth:`to_msg`'s message
        (patched into :attr:`template`), or that message (counted in :attr:`slow_encodes`).

        Raises:
            AdapterError: as :meth:`to_msg`; ``bad_stamp`` for a stamp outside [0, 2**31 s).
        """
        try:
            self._check_stamp(stamp_ns)
            tpl = self.template
            if tpl is not None:
                return tpl.encode(values, stamp_ns)
            self.slow_encodes += 1
            return self.to_msg(values, stamp_ns)
        except AdapterError as err:
            self._reject(err)
            raise

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.what}, {self.type} {self.field!r})"


def check_data_field(spec: Any, field: str, what: str) -> None:
    """The spec check of the types whose field is ``data`` (names, when given, one per value)."""
    if field != "data":
        raise AdapterError("wrong_type", f"{what}: {spec.type.rsplit('/', 1)[-1]} field must be 'data', got {field!r}")
    if spec.names and len(spec.names) != spec.view.size:
        raise AdapterError("wrong_type", f"{what}: {len(spec.names)} names for {spec.view.size} values")


class DataFieldCodec(ViewCodec):
    """Base of the view types whose one field is ``data`` (Float32MultiArray, f2c_msgs/ViewState): the default
    field and its check (:func:`check_data_field`). Not registered itself (no :attr:`ViewCodec.type`)."""

    @classmethod
    def default_field(cls, view: Any) -> str:
        return "data"

    @classmethod
    def check_field(cls, spec: Any, field: str, what: str) -> None:
        check_data_field(spec, field, what)

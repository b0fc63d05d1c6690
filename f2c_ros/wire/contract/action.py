"""The action topic: ``sensor_msgs/msg/JointState``, ``name`` = the scenario's ``action.names`` (default
:data:`~f2c_ros.wire.message_types.ACTION_NAMES`: hip1 knee1 hip2 knee2), ``effort`` = one float per name (float64
on the wire): the commands, or a multi-discrete action's category indices as floats (SUMO: each junction's next
green phase), ``header.stamp`` = the tick the action answers, ``frame_id`` empty.

The policy node (or the belief node hosting the policy) encodes it, the simulator and the belief node decode it,
and so does the bag reader. The values come back as float32 (what a continuous action is applied as) or, with
``dtype=float64`` (:meth:`ActionCodec.for_spec` of a multi-discrete action), exactly as sent, so that 1.0000001 is
refused as a category index rather than rounded to 1. A message that names the joints in another order is
reordered (slow path); other names are ``wrong_names``.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from f2c_ros.wire.cdr_patch import CdrTemplate
from f2c_ros.wire.codec import MessageCodec
from f2c_ros.wire.fields import check_vector, f64_array, header, ordered, time_to_ns
from f2c_ros.wire.message_types import ACTION_NAMES, JOINT_STATE, AdapterError
from f2c_ros.wire.raw_views import RawViewDecoder

__all__ = ["ACTION_NAMES", "ActionCodec", "ActionSpecLike"]


class ActionSpecLike(Protocol):
    """What :meth:`ActionCodec.for_spec` reads of a scenario's action (:class:`f2c_ros.scenario.ActionSpec`)."""

    @property
    def names(self) -> tuple[str, ...]: ...
    @property
    def discrete(self) -> bool: ...


class ActionCodec(MessageCodec):
    """The action messages of one scenario.

    Args:
        names: The joint names (the scenario's ``action.names``), in the order the values are given and returned.
        dtype: The values' type when read: float32, or float64 (as sent: a multi-discrete action).
        fast: Template encoding and raw decoding (False: messages built and deserialised).
    """

    type = JOINT_STATE

    def __init__(self, names: Sequence[str] = ACTION_NAMES, *, dtype: Any = np.float32, fast: bool = True) -> None:
        super().__init__("action", fast=fast)
        self.names = tuple(str(n) for n in names)
        self.size = len(self.names)
        self.dtype = np.dtype(dtype)
        if self.dtype not in (np.float32, np.float64):
            raise ValueError(f"action values are float32 or float64, not {self.dtype}")

    @classmethod
    def for_spec(cls, action: ActionSpecLike, *, fast: bool = True) -> ActionCodec:
        """The codec of a scenario's action: its names; read as float64 when it is multi-discrete."""
        return cls(action.names, dtype=np.float64 if action.discrete else np.float32, fast=fast)

    def to_msg(self, action: Any, stamp_ns: int) -> Any:
        """The action message for ``action`` (one value per name, finite) stamped ``stamp_ns``.

        Raises:
            AdapterError: wrong length, NaN/Inf.
        """
        x = check_vector(action, self.size, self.what)
        return self.message_class(header=header(stamp_ns), name=list(self.names), effort=f64_array(x))

    def from_msg(self, msg: Any) -> tuple[np.ndarray, int]:
        """``(action in the order of names, stamp_ns)``; the message's names, when sent, reorder.

        Raises:
            AdapterError: not a JointState (``wrong_type``), another number of values (``wrong_length``), NaN/Inf
                (``non_finite``), other names (``wrong_names``), a stamp before 0 or with nanosec >= 1e9
                (``bad_stamp``).
        """
        self._check_type(msg)
        x = check_vector(np.asarray(msg.effort, dtype=self.dtype), self.size, self.what, self.dtype)
        x = ordered(x, msg.name, self.names, self.what)
        return x, time_to_ns(int(msg.header.stamp.sec), int(msg.header.stamp.nanosec), self.what)

    def _make_template(self) -> CdrTemplate | None:
        return CdrTemplate.locate(self.to_msg, self.message_class, "<f8", self.size, stamped=True, what=self.what)

    def _make_decoder(self, template: CdrTemplate | None) -> RawViewDecoder | None:
        return RawViewDecoder.from_template(template, out_dtype=self.dtype, check_stamp=True)

    def encode(self, action: Any, stamp_ns: int) -> Any:
        """What to publish: the canonical CDR bytes of :meth:`to_msg`'s message (the template), or that message
        (counted in :attr:`slow_encodes`).

        Raises:
            AdapterError: as :meth:`to_msg`; ``bad_stamp`` for a stamp outside [0, 2**31 s).
        """
        try:
            self._check_stamp(stamp_ns)
            tpl = self.template
            if tpl is not None:
                return tpl.encode(action, stamp_ns)
            self.slow_encodes += 1
            return self.to_msg(action, stamp_ns)
        except AdapterError as err:
            self._reject(err)
            raise

    def __repr__(self) -> str:
        return f"ActionCodec({' '.join(self.names)}, {self.dtype})"

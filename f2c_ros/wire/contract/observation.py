"""The simulator's full observation: ``sensor_msgs/msg/JointState``, ``position`` = the flat observation (float64
on the wire, float32 values; a Dict simulator's non-image entries, flattened), no names, ``header.stamp`` = the
tick, ``frame_id`` empty. The simulator encodes it; every vector sensor decodes it and cuts its view out.

The size may be left open (``size=None``: a sensor does not know the simulator's observation size): then every
size is accepted, and the fast raw read is built for the size of the last message read the slow way (once per new
size), so a stream of one size is deserialised once.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from f2c_ros.wire.cdr_patch import CdrTemplate
from f2c_ros.wire.codec import MessageCodec
from f2c_ros.wire.fields import check_vector, f64_array, header, time_to_ns
from f2c_ros.wire.message_types import JOINT_STATE, AdapterError
from f2c_ros.wire.raw_views import RawViewDecoder

__all__ = ["ObservationCodec"]


def _template(size: int) -> CdrTemplate | None:
    codec = ObservationCodec(size, fast=False)
    return CdrTemplate.locate(codec.to_msg, codec.message_class, "<f8", size, stamped=True, what="observation")


class ObservationCodec(MessageCodec):
    """The observation messages.

    Args:
        size: Values per observation (checked both ways); ``None``: any (the raw read learns it).
        fast: Template encoding (a known size) and raw decoding (False: messages built and deserialised).
    """

    type = JOINT_STATE

    def __init__(self, size: int | None = None, *, fast: bool = True) -> None:
        super().__init__("observation", fast=fast)
        self.size = None if size is None else int(size)
        self._learnt: tuple[int, RawViewDecoder | None] | None = None

    def to_msg(self, observation: Any, stamp_ns: int) -> Any:
        """The observation message (``position`` = ``observation``) stamped ``stamp_ns``.

        Raises:
            AdapterError: not :attr:`size` values (when set), NaN/Inf.
        """
        x = np.asarray(observation, dtype=np.float32).reshape(-1)
        x = check_vector(x, x.shape[0] if self.size is None else self.size, self.what)
        return self.message_class(header=header(stamp_ns), position=f64_array(x))

    def from_msg(self, msg: Any) -> tuple[np.ndarray, int]:
        """``(observation float32, stamp_ns)``.

        Raises:
            AdapterError: not a JointState (``wrong_type``), not :attr:`size` values (``wrong_length``), NaN/Inf
                (``non_finite``), a stamp before 0 or with nanosec >= 1e9 (``bad_stamp``).
        """
        self._check_type(msg)
        x = np.asarray(msg.position, dtype=np.float32)
        x = check_vector(x, len(x) if self.size is None else self.size, self.what)
        return x, time_to_ns(int(msg.header.stamp.sec), int(msg.header.stamp.nanosec), self.what)

    # ------------------------------------------------------------------ the fast paths
    def _make_template(self) -> CdrTemplate | None:
        return None if self.size is None else _template(self.size)

    def _make_decoder(self, template: CdrTemplate | None) -> RawViewDecoder | None:
        return RawViewDecoder.from_template(template, check_stamp=True)

    @property
    def decodes_raw(self) -> bool:
        """Raw messages are read without deserialising them: with :attr:`size` set, when the layout was pinned
        down; without, from the first one of each size on (``fast``)."""
        return self.decoder is not None if self.size is not None else self.fast

    def _decode_raw(self, data: Any) -> tuple[np.ndarray, int | None] | None:
        if self.size is not None:
            return super()._decode_raw(data)
        learnt = self._learnt
        return None if learnt is None or learnt[1] is None else learnt[1].decode(data)

    def _learn(self, msg: Any, values: Any) -> None:
        if self.size is None and self.fast and (self._learnt is None or self._learnt[0] != len(values)):
            self._learnt = (len(values), self._make_decoder(_template(len(values))))

    def encode(self, observation: Any, stamp_ns: int) -> Any:
        """What to publish: the canonical CDR bytes (a known :attr:`size`: the template), or :meth:`to_msg`'s
        message (counted in :attr:`slow_encodes`).

        Raises:
            AdapterError: as :meth:`to_msg`; ``bad_stamp`` for a stamp outside [0, 2**31 s).
        """
        try:
            self._check_stamp(stamp_ns)
            tpl = self.template
            if tpl is not None:
                return tpl.encode(observation, stamp_ns)
            self.slow_encodes += 1
            return self.to_msg(observation, stamp_ns)
        except AdapterError as err:
            self._reject(err)
            raise

    def __repr__(self) -> str:
        return f"ObservationCodec({self.size if self.size is not None else 'any'} values)"

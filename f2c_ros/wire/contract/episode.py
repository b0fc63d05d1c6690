"""The episode topic: ``f2c_msgs/msg/EpisodeEvent``, stamped with the tick: ``kind`` START (an episode's first
tick: its reset observation) or END (its last tick), ``episode`` the index, at an END ``episode_return`` (the
float, exactly) and ``steps`` (the episode's length); 0 and 0 at a START. The simulator encodes it (reliable,
transient local: :func:`f2c_ros.wire.qos.episode_qos`), the sensors, the belief node, the launcher's monitor and
the bag reader decode it into an :class:`EpisodeEvent`. No raw fast path: two messages per episode.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from f2c_ros.wire.codec import MessageCodec
from f2c_ros.wire.fields import header, time_to_ns, uint_field
from f2c_ros.wire.message_types import EPISODE_EVENT, AdapterError

__all__ = ["EpisodeCodec", "EpisodeEvent"]


@dataclass(frozen=True)
class EpisodeEvent:
    """An episode start (``kind='start'``, ``episode_return`` None) or end (with the episode's return and its
    length in steps)."""

    kind: str
    index: int
    stamp_ns: int
    episode_return: float | None = None
    steps: int = 0
    """At an end: the episode's length in steps (its last tick's step; the reset tick is step 0). 0 at a start."""


class EpisodeCodec(MessageCodec):
    """The episode events (``fast`` has no effect: the type has no raw path)."""

    type = EPISODE_EVENT

    def __init__(self, *, fast: bool = True) -> None:
        super().__init__("episode", fast=fast)

    def to_msg(self, event: EpisodeEvent) -> Any:
        """The message of ``event``.

        Raises:
            AdapterError: a kind other than start/end (``bad_kind``), an end without a finite return
                (``non_finite``), index or steps not a uint32 (``wrong_type``).
        """
        cls = self.message_class
        if event.kind == "start":
            kind, ret, steps = cls.START, 0.0, 0
        elif event.kind == "end":
            if event.episode_return is None or not math.isfinite(event.episode_return):
                raise AdapterError("non_finite", f"episode end needs a finite return, got {event.episode_return}")
            kind, ret, steps = cls.END, float(event.episode_return), uint_field(event.steps, 32, "episode steps")
        else:
            raise AdapterError("bad_kind", f"episode event kind must be 'start' or 'end', got {event.kind!r}")
        return cls(header=header(event.stamp_ns), kind=kind, episode=uint_field(event.index, 32, "episode index"),
                   episode_return=ret, steps=steps)

    def from_msg(self, msg: Any) -> tuple[EpisodeEvent, int]:
        """``(event, stamp_ns)`` of an episode message.

        Raises:
            AdapterError: not an EpisodeEvent (``wrong_type``), a kind that is neither START nor END (``bad_kind``),
                a NaN/Inf return (``non_finite``), a stamp before 0 or with nanosec >= 1e9 (``bad_stamp``).
        """
        self._check_type(msg)
        ret = float(msg.episode_return)
        if not math.isfinite(ret):
            raise AdapterError("non_finite", f"episode {msg.episode}: return {ret}")
        stamp = time_to_ns(int(msg.header.stamp.sec), int(msg.header.stamp.nanosec), self.what)
        if msg.kind == msg.START:
            return EpisodeEvent("start", int(msg.episode), stamp), stamp
        if msg.kind == msg.END:
            return EpisodeEvent("end", int(msg.episode), stamp, ret, int(msg.steps)), stamp
        raise AdapterError("bad_kind", f"episode: kind {msg.kind}, neither START ({msg.START}) nor END ({msg.END})")

    def encode(self, event: EpisodeEvent) -> Any:
        """The message to publish (built: counted in :attr:`slow_encodes`).

        Raises:
            AdapterError: as :meth:`to_msg`; ``bad_stamp`` for a stamp outside [0, 2**31 s).
        """
        try:
            self._check_stamp(event.stamp_ns)
            self.slow_encodes += 1
            return self.to_msg(event)
        except AdapterError as err:
            self._reject(err)
            raise

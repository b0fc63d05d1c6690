"""``/clock``: ``rosgraph_msgs/msg/Clock``, the sim time (tick t at t / tick_hz seconds). The simulator encodes it;
the sensors (latency), the belief node and the bag reader decode it: the values are the time in nanoseconds (and
so is the stamp). No raw fast path.
"""
from __future__ import annotations

from typing import Any

from f2c_ros.wire.codec import MessageCodec
from f2c_ros.wire.fields import ns_to_stamp, time_to_ns
from f2c_ros.wire.message_types import CLOCK, AdapterError

__all__ = ["ClockCodec"]


class ClockCodec(MessageCodec):
    """Clock messages (``fast`` has no effect: the type has no raw path)."""

    type = CLOCK

    def __init__(self, *, fast: bool = True) -> None:
        super().__init__("clock", fast=fast)

    def to_msg(self, stamp_ns: int) -> Any:
        """The clock at ``stamp_ns``."""
        return self.message_class(clock=ns_to_stamp(stamp_ns))

    def from_msg(self, msg: Any) -> tuple[int, int]:
        """``(sim time ns, sim time ns)``.

        Raises:
            AdapterError: not a Clock (``wrong_type``), a time before 0 or with nanosec >= 1e9 (``bad_stamp``).
        """
        self._check_type(msg)
        t = time_to_ns(int(msg.clock.sec), int(msg.clock.nanosec), self.what)
        return t, t

    def encode(self, stamp_ns: int) -> Any:
        """The message to publish (built: counted in :attr:`slow_encodes`).

        Raises:
            AdapterError: ``bad_stamp`` for a time outside [0, 2**31 s).
        """
        try:
            self._check_stamp(stamp_ns)
            self.slow_encodes += 1
            return self.to_msg(stamp_ns)
        except AdapterError as err:
            self._reject(err)
            raise

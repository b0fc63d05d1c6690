"""The reward topic: ``geometry_msgs/msg/Vector3Stamped`` stamped with the tick: ``x`` the step's reward, ``y`` the
episode's return so far, ``z`` 1 at the episode's last tick (else 0); 0, 0, 0 at a reset tick. The simulator
encodes it, the launcher's monitor and the bag reader (its stamps are the bag's ticks) decode it into a
:class:`RewardSample`. No raw fast path: the message is three floats and a stamp.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from f2c_ros.wire.codec import MessageCodec
from f2c_ros.wire.fields import check_vector, header, time_to_ns
from f2c_ros.wire.message_types import VECTOR3_STAMPED, AdapterError

__all__ = ["RewardCodec", "RewardSample"]


@dataclass(frozen=True)
class RewardSample:
    """One reward message: the step's reward, the episode return so far, whether the episode ended."""

    reward: float
    episode_return: float
    done: bool
    stamp_ns: int


class RewardCodec(MessageCodec):
    """The reward messages (``fast`` has no effect: the type has no raw path)."""

    type = VECTOR3_STAMPED

    def __init__(self, *, fast: bool = True) -> None:
        super().__init__("reward", fast=fast)

    def to_msg(self, reward: float, episode_return: float, done: bool, stamp_ns: int) -> Any:
        """x ``reward``, y ``episode_return``, z 1.0 when ``done`` (else 0.0), stamped ``stamp_ns``.

        Raises:
            AdapterError: a NaN/Inf reward or return (``non_finite``).
        """
        from geometry_msgs.msg import Vector3

        x = check_vector([reward, episode_return], 2, self.what, float)
        return self.message_class(header=header(stamp_ns),
                                  vector=Vector3(x=float(x[0]), y=float(x[1]), z=1.0 if done else 0.0))

    def from_msg(self, msg: Any) -> tuple[RewardSample, int]:
        """``(sample, stamp_ns)`` of a reward message (done: z >= 0.5).

        Raises:
            AdapterError: not a Vector3Stamped (``wrong_type``), NaN/Inf (``non_finite``), a stamp before 0 or with
                nanosec >= 1e9 (``bad_stamp``).
        """
        self._check_type(msg)
        v = msg.vector
        check_vector([v.x, v.y, v.z], 3, self.what, float)
        stamp = time_to_ns(int(msg.header.stamp.sec), int(msg.header.stamp.nanosec), self.what)
        return RewardSample(float(v.x), float(v.y), v.z >= 0.5, stamp), stamp

    def encode(self, reward: float, episode_return: float, done: bool, stamp_ns: int) -> Any:
        """The message to publish (built: counted in :attr:`slow_encodes`).

        Raises:
            AdapterError: as :meth:`to_msg`; ``bad_stamp`` for a stamp outside [0, 2**31 s).
        """
        try:
            self._check_stamp(stamp_ns)
            self.slow_encodes += 1
            return self.to_msg(reward, episode_return, done, stamp_ns)
        except AdapterError as err:
            self._reject(err)
            raise

"""The old message helpers of the scenario contract's topics, kept as thin wrappers of the codecs for the importers not
switched yet (``f2c_ros/nodes/belief_node.py``; tests and benches), plus re-exports of the names they used.
New code calls the codecs: :mod:`f2c_ros.wire.contract` (action, belief, observation, episode, reward, skipped,
clock), :mod:`f2c_ros.wire.codecs` (the views); the shared field helpers are :mod:`f2c_ros.wire.fields`, the type
names and :class:`AdapterError` :mod:`f2c_ros.wire.message_types`. Pure functions, no Node.

===========================================  ====================================================================
function                                     codec
===========================================  ====================================================================
:func:`observation_to_msg`, ``_from_msg``    :class:`~f2c_ros.wire.contract.ObservationCodec` ``to_msg`` / ``from_msg``
:func:`action_to_msg`, ``_from_msg``         :class:`~f2c_ros.wire.contract.ActionCodec`
:class:`ActionMessage`                       :class:`~f2c_ros.wire.contract.ActionCodec` ``encode`` (its template)
:func:`belief_to_msg`, ``_from_msg``         :class:`~f2c_ros.wire.contract.BeliefCodec` (``from_msg`` gives the
                                             :class:`BeliefSample` alone)
:func:`reward_to_msg`, ``_from_msg``         :class:`~f2c_ros.wire.contract.RewardCodec`
:func:`episode_to_msg`, ``_from_msg``        :class:`~f2c_ros.wire.contract.EpisodeCodec`
:func:`skip_to_msg`, ``_from_msg``           :class:`~f2c_ros.wire.contract.SkipCodec`
:func:`clock_to_msg`, ``_from_msg``          :class:`~f2c_ros.wire.contract.ClockCodec`
===========================================  ====================================================================

The wrappers use codecs without fast paths (``fast=False``), one per layout, made once; their results and
refusals (:class:`AdapterError`, reason in :data:`REASONS`) are the codecs'.
"""
from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from f2c_ros.wire.contract import (
    ActionCodec,
    BeliefCodec,
    BeliefSample,
    ClockCodec,
    EpisodeCodec,
    EpisodeEvent,
    ObservationCodec,
    RewardCodec,
    RewardSample,
    SkipCodec,
)
from f2c_ros.wire.fields import (
    check_type,
    check_vector,
    f32_array,
    f64_array,
    header,
    ns_to_stamp,
    ordered,
    stamp_to_ns,
)
from f2c_ros.wire.message_types import (
    ACTION_NAMES,
    BELIEF,
    EPISODE_EVENT,
    FLOAT32_MULTI_ARRAY,
    IMAGE,
    JOINT_STATE,
    LASER_SCAN,
    REASONS,
    TWIST_STAMPED,
    VIEW_STATE,
    AdapterError,
)
from f2c_ros.wire.ros_env import get_message_class

__all__ = [
    "ACTION_NAMES",
    "BELIEF",
    "EPISODE_EVENT",
    "FLOAT32_MULTI_ARRAY",
    "IMAGE",
    "JOINT_STATE",
    "LASER_SCAN",
    "REASONS",
    "TWIST_STAMPED",
    "VIEW_STATE",
    "ActionMessage",
    "AdapterError",
    "BeliefSample",
    "EpisodeEvent",
    "RewardSample",
    "action_from_msg",
    "action_to_msg",
    "belief_from_msg",
    "belief_to_msg",
    "check_type",
    "check_vector",
    "clock_from_msg",
    "clock_to_msg",
    "episode_from_msg",
    "episode_to_msg",
    "f32_array",
    "f64_array",
    "get_message_class",
    "header",
    "ns_to_stamp",
    "observation_from_msg",
    "observation_to_msg",
    "ordered",
    "reward_from_msg",
    "reward_to_msg",
    "skip_from_msg",
    "skip_to_msg",
    "stamp_to_ns",
]

_CLOCK, _EPISODE, _REWARD, _SKIP = ClockCodec(fast=False), EpisodeCodec(fast=False), RewardCodec(fast=False), \
    SkipCodec(fast=False)


@lru_cache(maxsize=64)
def _action(names: tuple[str, ...], dtype: Any) -> ActionCodec:
    return ActionCodec(names, dtype=dtype, fast=False)


@lru_cache(maxsize=64)
def _observation(size: int | None) -> ObservationCodec:
    return ObservationCodec(size, fast=False)


@lru_cache(maxsize=64)
def _belief(dim: int | None, views: tuple[str, ...] | None, frame_id: str | None) -> BeliefCodec:
    return BeliefCodec(dim, views, frame_id, fast=False)


# ---------------------------------------------------------------------------------------------- contract topics
def observation_to_msg(obs: Any, stamp_ns: int) -> Any:
    """The simulator's full observation as a JointState (``ObservationCodec().to_msg``)."""
    return _observation(None).to_msg(obs, stamp_ns)


def observation_from_msg(msg: Any, size: int | None = None) -> tuple[np.ndarray, int]:
    """``(observation float32, stamp_ns)`` (``ObservationCodec(size).from_msg``)."""
    return _observation(None if size is None else int(size)).from_msg(msg)


def action_to_msg(action: Any, stamp_ns: int, names: Sequence[str] = ACTION_NAMES) -> Any:
    """An action JointState (``ActionCodec(names).to_msg``)."""
    return _action(names if type(names) is tuple else tuple(names), np.float32).to_msg(action, stamp_ns)


class ActionMessage:
    """The action JointState as ONE reused message for a hot loop: names are set once, :meth:`fill` rewrites only
    the stamp and ``effort``. Publish the returned message before the next :meth:`fill` (rclpy serialises it inside
    ``publish``). New code publishes ``ActionCodec(names).encode(action, stamp_ns)`` (CDR bytes)."""

    def __init__(self, names: Sequence[str] = ACTION_NAMES) -> None:
        from sensor_msgs.msg import JointState

        self.names = tuple(names)
        self.msg = JointState(name=list(self.names))

    def fill(self, action: Any, stamp_ns: int | None = None, stamp: Any = None) -> Any:
        """The message carrying ``action`` (validated like :func:`action_to_msg`), stamped ``stamp_ns``
        or with the ``builtin_interfaces/Time`` ``stamp``.

        Raises:
            AdapterError: wrong length or NaN/Inf.
        """
        x = check_vector(action, len(self.names), "action")
        msg = self.msg
        if stamp is not None:
            msg.header.stamp = stamp
        else:
            t = msg.header.stamp
            t.sec, t.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        msg.effort = f64_array(x)
        return msg


def action_from_msg(msg: Any, names: Sequence[str] = ACTION_NAMES, dtype: Any = np.float32) -> tuple[np.ndarray, int]:
    """``(action in the order of names, stamp_ns)`` (``ActionCodec(names, dtype=dtype).from_msg``)."""
    return _action(names if type(names) is tuple else tuple(names), dtype).from_msg(msg)


def belief_to_msg(mean: Any, variance: Any, stamp_ns: int, *, tick: int = 0, episode: int = 0,
                  views: Sequence[str] = (), fused: Any = None, frame_id: str = "") -> Any:
    """The belief message (``BeliefCodec(views=views, frame_id=frame_id).to_msg``)."""
    return _belief(None, tuple(str(v) for v in views), str(frame_id)).to_msg(mean, variance, stamp_ns, tick=tick,
                                                                             episode=episode, fused=fused)


def belief_from_msg(msg: Any, dim: int | None = None, views: Sequence[str] | None = None) -> BeliefSample:
    """Read a belief message (``BeliefCodec(dim, views).from_msg``, the sample)."""
    return _belief(None if dim is None else int(dim), None if views is None else tuple(str(v) for v in views),
                   None).from_msg(msg)[0]


def reward_to_msg(reward: float, episode_return: float, done: bool, stamp_ns: int) -> Any:
    """Vector3Stamped: x reward, y return so far, z 1.0 at episode end (``RewardCodec().to_msg``)."""
    return _REWARD.to_msg(reward, episode_return, done, stamp_ns)


def reward_from_msg(msg: Any) -> RewardSample:
    """Read a reward message (``RewardCodec().from_msg``, the sample)."""
    return _REWARD.from_msg(msg)[0]


def episode_to_msg(event: EpisodeEvent) -> Any:
    """``f2c_msgs/msg/EpisodeEvent`` of ``event`` (``EpisodeCodec().to_msg``)."""
    return _EPISODE.to_msg(event)


def episode_from_msg(msg: Any) -> EpisodeEvent:
    """Read an episode event (``EpisodeCodec().from_msg``, the event)."""
    return _EPISODE.from_msg(msg)[0]


def skip_to_msg(view: str, stamp_ns: int) -> Any:
    """The skip announcement of ``view`` for the tick ``stamp_ns`` (``SkipCodec(view).to_msg``)."""
    return SkipCodec(view, fast=False).to_msg(stamp_ns)


def skip_from_msg(msg: Any) -> tuple[str, int]:
    """``(view name, stamp ns)`` of a skip announcement (``SkipCodec().from_msg``)."""
    return _SKIP.from_msg(msg)


def clock_to_msg(stamp_ns: int) -> Any:
    """rosgraph_msgs/Clock at ``stamp_ns`` (``ClockCodec().to_msg``)."""
    return _CLOCK.to_msg(stamp_ns)


def clock_from_msg(msg: Any) -> int:
    """Sim time of a Clock message in nanoseconds (``ClockCodec().from_msg``)."""
    return _CLOCK.from_msg(msg)[0]

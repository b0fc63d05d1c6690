"""Message <-> array adapters for the scenario contract's non-view topics (``config/bipedal_ros.yaml``), and the
helpers the view codecs share; pure functions, no Node.

The view messages (by the sensor's :class:`~f2c_ros.scenario.SensorSpec`: ``type`` + ``field`` + ``names``) have
one codec per type: :mod:`f2c_ros.wire.codecs` (``codec_for(spec).to_msg`` / ``from_msg`` / ``encode`` /
``decode``). ``AdapterError.reason`` is one of :data:`REASONS` (the belief node counts rejections by it).

The contract's other topics have their own pairs:

===========  =====================================  ==========================================================
topic        type                                   content
===========  =====================================  ==========================================================
observation  ``sensor_msgs/msg/JointState``         ``position`` = the full observation, no names
action       ``sensor_msgs/msg/JointState``         ``name`` = the scenario's ``action.names`` (default hip1
                                                    knee1 hip2 knee2), ``effort`` = one float per name: the
                                                    commands, or a multi-discrete action's category indices
                                                    as floats (SUMO: junction ids, phase 0-3)
belief       ``f2c_msgs/msg/Belief``                stamp = the tick, frame_id = the scenario name, ``tick``,
                                                    ``episode``, ``mean`` (float32), ``variance`` (float64),
                                                    ``views`` and ``fused`` (which views were fused);
                                                    :func:`belief_to_msg` / :func:`belief_from_msg`
reward       ``geometry_msgs/msg/Vector3Stamped``   x reward, y return so far, z 1 at episode end
episode      ``f2c_msgs/msg/EpisodeEvent``          ``kind`` START / END, ``episode``, ``episode_return`` and
                                                    ``steps`` (at END); :class:`EpisodeEvent`
clock        ``rosgraph_msgs/msg/Clock``            sim time
skipped      ``std_msgs/msg/Header``                the header a view's message at that tick would have carried
                                                    (stamp = the tick, ``frame_id`` = the view name), published
                                                    by a sensor for a tick it sends nothing for
                                                    (:func:`skip_to_msg`)
===========  =====================================  ==========================================================

The ``f2c_msgs`` types are the project's interface package (``f2c_msgs/``); every bag the project records embeds
their definitions (:mod:`f2c_ros.bags.bag_writer`), so strict readers decode them without the package installed.
"""

from __future__ import annotations

import array
import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from f2c_ros.wire.message_types import (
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

ACTION_NAMES = ("hip1", "knee1", "hip2", "knee2")
"""Joint names of the action message by default (BipedalWalker's motor order; a scenario names its own in
``action.names``: :class:`f2c_ros.scenario.ActionSpec`)."""


# ---------------------------------------------------------------------------------------------- time
def stamp_to_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Any:
    """Integer nanoseconds (>= 0) -> ``builtin_interfaces/Time``."""
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def header(stamp_ns: int, frame_id: str = "") -> Any:
    """``std_msgs/Header`` stamped ``stamp_ns`` with ``frame_id``."""
    from std_msgs.msg import Header

    return Header(stamp=ns_to_stamp(stamp_ns), frame_id=frame_id)


# ---------------------------------------------------------------------------------------------- helpers
def f32_array(values: Any) -> array.array:
    """A float32 ``array.array`` (what rclpy takes for a float32[] field without converting)."""
    return array.array("f", np.ascontiguousarray(values, dtype=np.float32).reshape(-1).tobytes())


def f64_array(values: Any) -> array.array:
    """A float64 ``array.array`` (a float64[] field)."""
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).reshape(-1).tobytes())


def check_vector(values: Any, size: int, what: str, dtype: Any = np.float32) -> np.ndarray:
    """Validate an outgoing or incoming vector: length ``size``, all finite; returns ``dtype`` (float32)."""
    x = np.asarray(values, dtype=dtype).reshape(-1)
    if x.shape[0] != size:
        raise AdapterError("wrong_length", f"{what}: {x.shape[0]} values, expected {size}")
    if not np.isfinite(x).all():
        bad = np.flatnonzero(~np.isfinite(x)).tolist()
        raise AdapterError("non_finite", f"{what}: NaN/Inf at index {bad}")
    return x


def _uint(value: Any, bits: int, what: str) -> int:
    """An unsigned integer field's value (``bits`` wide), or :class:`AdapterError` ``wrong_type``."""
    try:
        v = operator.index(value)
    except TypeError:
        raise AdapterError("wrong_type", f"{what}: expected an integer, got {value!r}") from None
    if not 0 <= v < 1 << bits:
        raise AdapterError("wrong_type", f"{what}: {v} is out of the uint{bits} range")
    return v


def check_type(msg: Any, msgtype: str, what: str) -> None:
    """:class:`AdapterError` ``wrong_type`` unless ``msg`` is a ``msgtype`` message."""
    cls = get_message_class(msgtype)
    if not isinstance(msg, cls):
        raise AdapterError("wrong_type", f"{what}: expected {msgtype}, got {type(msg).__name__}")


def ordered(values: np.ndarray, got: Sequence[str], want: Sequence[str], what: str) -> np.ndarray:
    """Values in the order of ``want`` when the message names them (empty names: order as sent)."""
    got = list(got)
    if not got or not want or got == list(want):
        return values
    if sorted(got) != sorted(want) or len(got) != len(values):
        raise AdapterError("wrong_names", f"{what}: names {got}, expected {list(want)}")
    return values[[got.index(n) for n in want]]


# ---------------------------------------------------------------------------------------------- contract topics
def observation_to_msg(obs: Any, stamp_ns: int) -> Any:
    """The simulator's full observation as a JointState (``position`` = the observation, no names)."""
    from sensor_msgs.msg import JointState

    x = np.asarray(obs, dtype=np.float32).reshape(-1)
    return JointState(header=header(stamp_ns), position=f64_array(x))


def observation_from_msg(msg: Any, size: int | None = None) -> tuple[np.ndarray, int]:
    """``(observation float32, stamp_ns)``; ``size`` (when given) is checked, as is finiteness."""
    check_type(msg, JOINT_STATE, "observation")
    x = np.asarray(msg.position, dtype=np.float32)
    return check_vector(x, len(x) if size is None else size, "observation"), stamp_to_ns(msg.header.stamp)


def action_to_msg(action: Any, stamp_ns: int, names: Sequence[str] = ACTION_NAMES) -> Any:
    """An action JointState: ``name`` = ``names`` (the scenario's ``action.names``), ``effort`` = the action's
    values as float64 (a multi-discrete action's indices exactly), stamped with the tick it answers."""
    from sensor_msgs.msg import JointState

    x = check_vector(action, len(names), "action")
    return JointState(header=header(stamp_ns), name=list(names), effort=f64_array(x))


class ActionMessage:
    """The action JointState of :func:`action_to_msg` as ONE reused message for a hot loop: names are set
    once, :meth:`fill` rewrites only the stamp and ``effort`` (1 us instead of 11 us here). Publish the
    returned message before the next :meth:`fill` (rclpy serialises it inside ``publish``)."""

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
    """``(action in the order of names, stamp_ns)`` (the message's names, when sent, reorder). ``dtype``:
    float32 (the default, what a continuous action is applied as) or float64 (the wire's values as sent: to
    check that a multi-discrete action's values are integers before any cast)."""
    check_type(msg, JOINT_STATE, "action")
    x = check_vector(np.asarray(msg.effort, dtype=dtype), len(names), "action", dtype)
    return ordered(x, msg.name, names, "action"), stamp_to_ns(msg.header.stamp)


@dataclass(frozen=True, eq=False)
class BeliefSample:
    """One belief message (:func:`belief_from_msg`)."""

    mean: np.ndarray
    """Belief mean, float32 [D]."""
    variance: np.ndarray
    """Diagonal belief variance, float64 [D] (exactly as sent: ``log`` of it is the filter's log-variance)."""
    stamp_ns: int
    """The tick (sim time)."""
    tick: int = 0
    """The belief node's tick counter (0, 1, ... since it started)."""
    episode: int = 0
    """Index of the episode the tick belongs to."""
    views: tuple[str, ...] = ()
    """The scenario's view names, in its order."""
    fused: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    """bool [V]: ``views[i]`` was fused at this tick."""
    frame_id: str = ""
    """The scenario name (header.frame_id)."""


def belief_to_msg(mean: Any, variance: Any, stamp_ns: int, *, tick: int = 0, episode: int = 0,
                  views: Sequence[str] = (), fused: Any = None, frame_id: str = "") -> Any:
    """The belief message (``f2c_msgs/msg/Belief``): header stamp ``stamp_ns`` and ``frame_id`` (the scenario
    name), the tick counter and episode index, ``mean`` as float32, ``variance`` as float64 (exactly as given),
    the view names and which of them were fused (``fused``: bool per view; None = none).

    Raises:
        AdapterError: mean and variance of different lengths, NaN/Inf, ``fused`` not one entry per view
            (``wrong_length``), tick or episode not an unsigned integer of its field (``wrong_type``).
    """
    with np.errstate(over="ignore"):               # out of float32 range -> inf: rejected below
        m = np.asarray(mean, dtype=np.float32).reshape(-1)
    v = check_vector(variance, m.shape[0], "belief variance", np.float64)   # kept float64, as the belief node sends it
    m = check_vector(m, m.shape[0], "belief mean")
    names = [str(n) for n in views]
    f = np.zeros(len(names), bool) if fused is None else np.asarray(fused, dtype=bool).reshape(-1)
    if f.shape[0] != len(names):
        raise AdapterError("wrong_length", f"belief: {f.shape[0]} fused flags for {len(names)} views")
    cls = get_message_class(BELIEF)
    return cls(header=header(stamp_ns, frame_id), tick=_uint(tick, 64, "belief tick"),
               episode=_uint(episode, 32, "belief episode"), mean=f32_array(m), variance=f64_array(v), views=names,
               fused=f.tolist())


def belief_from_msg(msg: Any, dim: int | None = None, views: Sequence[str] | None = None) -> BeliefSample:
    """Read a belief message; ``dim`` (the latent size) and ``views`` (the scenario's view names), when given,
    are checked.

    Raises:
        AdapterError: not a Belief (``wrong_type``), mean or variance of another length, or ``fused`` not one
            flag per view (``wrong_length``), NaN/Inf (``non_finite``), other view names (``wrong_names``).
    """
    check_type(msg, BELIEF, "belief")
    m = np.asarray(msg.mean, dtype=np.float32)
    d = len(m) if dim is None else int(dim)
    mean = check_vector(m, d, "belief mean")
    var = check_vector(np.asarray(msg.variance, dtype=np.float64), d, "belief variance", np.float64)
    names = tuple(msg.views)
    if views is not None and list(names) != list(views):
        raise AdapterError("wrong_names", f"belief: views {list(names)}, expected {list(views)}")
    fused = np.asarray(msg.fused, dtype=bool).reshape(-1)
    if fused.shape[0] != len(names):
        raise AdapterError("wrong_length", f"belief: {fused.shape[0]} fused flags for {len(names)} views")
    return BeliefSample(mean, var, stamp_to_ns(msg.header.stamp), int(msg.tick), int(msg.episode), names, fused,
                        str(msg.header.frame_id))


@dataclass(frozen=True)
class RewardSample:
    """One reward message: the step's reward, the episode return so far, whether the episode ended."""

    reward: float
    episode_return: float
    done: bool
    stamp_ns: int


def reward_to_msg(reward: float, episode_return: float, done: bool, stamp_ns: int) -> Any:
    """Vector3Stamped: x reward, y return so far, z 1.0 at episode end (else 0.0)."""
    from geometry_msgs.msg import Vector3, Vector3Stamped

    return Vector3Stamped(header=header(stamp_ns),
                          vector=Vector3(x=float(reward), y=float(episode_return), z=1.0 if done else 0.0))


def reward_from_msg(msg: Any) -> RewardSample:
    """Read a reward message (NaN/Inf rejected)."""
    check_type(msg, "geometry_msgs/msg/Vector3Stamped", "reward")
    v = msg.vector
    check_vector([v.x, v.y, v.z], 3, "reward")
    return RewardSample(float(v.x), float(v.y), v.z >= 0.5, stamp_to_ns(msg.header.stamp))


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


def episode_to_msg(event: EpisodeEvent) -> Any:
    """``f2c_msgs/msg/EpisodeEvent`` stamped with the tick time: ``kind`` START or END, ``episode`` the index,
    at an end ``episode_return`` (the float, exactly) and ``steps``; 0 and 0 at a start.

    Raises:
        AdapterError: a kind other than start/end (``bad_kind``), an end without a finite return
            (``non_finite``), index or steps not a uint32 (``wrong_type``).
    """
    cls = get_message_class(EPISODE_EVENT)
    if event.kind == "start":
        kind, ret, steps = cls.START, 0.0, 0
    elif event.kind == "end":
        if event.episode_return is None or not math.isfinite(event.episode_return):
            raise AdapterError("non_finite", f"episode end needs a finite return, got {event.episode_return}")
        kind, ret, steps = cls.END, float(event.episode_return), _uint(event.steps, 32, "episode steps")
    else:
        raise AdapterError("bad_kind", f"episode event kind must be 'start' or 'end', got {event.kind!r}")
    return cls(header=header(event.stamp_ns), kind=kind, episode=_uint(event.index, 32, "episode index"),
               episode_return=ret, steps=steps)


def episode_from_msg(msg: Any) -> EpisodeEvent:
    """Read an episode event.

    Raises:
        AdapterError: not an EpisodeEvent (``wrong_type``), a kind that is neither START nor END (``bad_kind``),
            a NaN/Inf return (``non_finite``).
    """
    check_type(msg, EPISODE_EVENT, "episode")
    ret = float(msg.episode_return)
    if not math.isfinite(ret):
        raise AdapterError("non_finite", f"episode {msg.episode}: return {ret}")
    stamp = stamp_to_ns(msg.header.stamp)
    if msg.kind == msg.START:
        return EpisodeEvent("start", int(msg.episode), stamp)
    if msg.kind == msg.END:
        return EpisodeEvent("end", int(msg.episode), stamp, ret, int(msg.steps))
    raise AdapterError("bad_kind", f"episode: kind {msg.kind}, neither START ({msg.START}) nor END ({msg.END})")


def skip_to_msg(view: str, stamp_ns: int) -> Any:
    """The skip announcement of ``view`` for the tick ``stamp_ns``: a std_msgs/Header equal to the header the
    view's message would have carried (its codec's ``to_msg``: ``frame_id`` = the view name, stamped with the
    tick)."""
    return header(stamp_ns, view)


def skip_from_msg(msg: Any) -> tuple[str, int]:
    """``(view name, stamp ns)`` of a skip announcement (raises :class:`AdapterError` ``bad_frame_id`` for an
    empty frame_id)."""
    check_type(msg, "std_msgs/msg/Header", "skipped")
    if not msg.frame_id:
        raise AdapterError("bad_frame_id", "skipped: the frame_id must name the view")
    return msg.frame_id, stamp_to_ns(msg.stamp)


def clock_to_msg(stamp_ns: int) -> Any:
    """rosgraph_msgs/Clock at ``stamp_ns``."""
    from rosgraph_msgs.msg import Clock

    return Clock(clock=ns_to_stamp(stamp_ns))


def clock_from_msg(msg: Any) -> int:
    """Sim time of a Clock message in nanoseconds."""
    return stamp_to_ns(msg.clock)

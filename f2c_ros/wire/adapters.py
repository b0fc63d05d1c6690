"""Message <-> array adapters for the scenario contract (``config/bipedal_ros.yaml``); pure functions, no Node.

View messages, by the sensor's :class:`~f2c_ros.scenario.SensorSpec` (``type`` + ``field`` + ``names``):

=====================================  ================================  =========================================
type                                   field                             values
=====================================  ================================  =========================================
``sensor_msgs/msg/JointState``         ``position|velocity|effort``      that array; ``name`` = the spec's names
``geometry_msgs/msg/TwistStamped``     ``linear.xy`` (any of ``linear``/ the named axes, in order; several groups
                                       ``angular`` + axes ``xyz``, e.g.  joined by ``,``: ``linear.xy,angular.z``)
                                       ``linear.xyz,angular.z``)
``f2c_msgs/msg/ViewState``             ``data``                          ``data`` (float32); ``names`` = the spec's
                                                                         names (a permutation reorders, as for
                                                                         JointState)
``std_msgs/msg/Float32MultiArray``     ``data``                          ``data``; one layout dim labelled with the
                                                                         view name (headerless: stamp ``None``)
``sensor_msgs/msg/LaserScan``          ``ranges``                        ``ranges`` (BipedalWalker lidar geometry:
                                                                         angles ``i * 1.5 / n``, range in [0, 1])
``sensor_msgs/msg/Image``              ``rgb8`` | ``mono8`` (default by  uint8 ``[C, H, W]`` (C = 3 for rgb8,
                                       the view's channels)              1 for mono8)
=====================================  ================================  =========================================

:func:`to_msg` builds a message stamped ``stamp_ns`` (header ``frame_id`` = the view name);
:func:`from_msg` returns ``(values, stamp_ns)`` (float32 for vectors, uint8 for images; ``stamp_ns`` is
``None`` for headerless types) and raises :class:`AdapterError` when the message does not fit the spec
(a ViewState or MultiArray labelled for another view: ``wrong_label``).
``AdapterError.reason`` is one of :data:`REASONS` (the belief node counts rejections by it).

The contract's other topics have their own pairs:

===========  =====================================  ==========================================================
topic        type                                   content
===========  =====================================  ==========================================================
observation  ``sensor_msgs/msg/JointState``         ``position`` = the full observation, no names
action       ``sensor_msgs/msg/JointState``         ``effort``, names hip1 knee1 hip2 knee2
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
from typing import TYPE_CHECKING, Any

import numpy as np

from f2c_ros.wire.message_types import (
    BELIEF,
    EPISODE_EVENT,
    FLOAT32_MULTI_ARRAY,
    IMAGE,
    JOINT_STATE,
    LASER_SCAN,
    REASONS,
    SUPPORTED_TYPES,
    TWIST_STAMPED,
    VIEW_STATE,
    AdapterError,
    check_spec,
    default_field,
    field_of,
    twist_parts,
)
from f2c_ros.wire.ros_env import get_message_class

if TYPE_CHECKING:
    from f2c_ros.scenario import SensorSpec

__all__ = [
    "ACTION_NAMES",
    "BELIEF",
    "EPISODE_EVENT",
    "REASONS",
    "SUPPORTED_TYPES",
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
    "check_spec",
    "clock_from_msg",
    "clock_to_msg",
    "default_field",
    "episode_from_msg",
    "episode_to_msg",
    "from_msg",
    "message_class",
    "ns_to_stamp",
    "observation_from_msg",
    "observation_to_msg",
    "reward_from_msg",
    "reward_to_msg",
    "skip_from_msg",
    "skip_to_msg",
    "stamp_to_ns",
    "to_msg",
]

ACTION_NAMES = ("hip1", "knee1", "hip2", "knee2")
"""Joint names of the action message (BipedalWalker's motor order)."""

_LIDAR_SPAN_RAD = 1.5  # BipedalWalker: ray i at angle 1.5 * i / n


# ---------------------------------------------------------------------------------------------- time
def stamp_to_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Any:
    """Integer nanoseconds (>= 0) -> ``builtin_interfaces/Time``."""
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def _header(stamp_ns: int, frame_id: str = "") -> Any:
    from std_msgs.msg import Header

    return Header(stamp=ns_to_stamp(stamp_ns), frame_id=frame_id)


# ---------------------------------------------------------------------------------------------- helpers
def _f32(values: Any) -> array.array:
    return array.array("f", np.ascontiguousarray(values, dtype=np.float32).reshape(-1).tobytes())


def _f64(values: Any) -> array.array:
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).reshape(-1).tobytes())


def _vector(values: Any, size: int, what: str, dtype: Any = np.float32) -> np.ndarray:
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


def _check_type(msg: Any, msgtype: str, what: str) -> None:
    cls = get_message_class(msgtype)
    if not isinstance(msg, cls):
        raise AdapterError("wrong_type", f"{what}: expected {msgtype}, got {type(msg).__name__}")


def _ordered(values: np.ndarray, got: Sequence[str], want: Sequence[str], what: str) -> np.ndarray:
    """Values in the order of ``want`` when the message names them (empty names: order as sent)."""
    got = list(got)
    if not got or not want or got == list(want):
        return values
    if sorted(got) != sorted(want) or len(got) != len(values):
        raise AdapterError("wrong_names", f"{what}: names {got}, expected {list(want)}")
    return values[[got.index(n) for n in want]]


def message_class(spec: SensorSpec) -> type:
    """The Python message class of a sensor's topic."""
    return get_message_class(spec.type)


# ---------------------------------------------------------------------------------------------- view messages
def to_msg(spec: SensorSpec, values: Any, stamp_ns: int) -> Any:
    """Build the view message of ``spec`` holding ``values`` (vector: ``view.size`` floats; image: ``[C, H, W]``
    uint8, or floats in [0, 1] scaled to 0..255), stamped ``stamp_ns`` where the type has a header.

    Raises:
        AdapterError: Wrong length/shape or non-finite values (nothing malformed is ever published).
    """
    t, f, view = spec.type, field_of(spec), spec.view
    cls = get_message_class(t)
    what = f"view {view.name!r}"
    if t == IMAGE:
        return _image_to_msg(cls, values, f, view, stamp_ns)
    x = _vector(values, view.size, what)
    if t == JOINT_STATE:
        msg = cls(header=_header(stamp_ns, view.name), name=list(spec.names))
        setattr(msg, f, _f64(x))
        return msg
    if t == TWIST_STAMPED:
        msg = cls(header=_header(stamp_ns, view.name))
        for (vec, axis), v in zip(twist_parts(f), x.tolist()):
            setattr(getattr(msg.twist, vec), axis, float(v))
        return msg
    if t == VIEW_STATE:
        return cls(header=_header(stamp_ns, view.name), names=list(spec.names), data=_f32(x))
    if t == FLOAT32_MULTI_ARRAY:
        from std_msgs.msg import MultiArrayDimension, MultiArrayLayout

        layout = MultiArrayLayout(dim=[MultiArrayDimension(label=view.name, size=view.size, stride=view.size)],
                                  data_offset=0)
        return cls(layout=layout, data=_f32(x))
    if t == LASER_SCAN:
        n = view.size
        inc = _LIDAR_SPAN_RAD / n
        return cls(header=_header(stamp_ns, view.name), angle_min=0.0, angle_max=inc * (n - 1), angle_increment=inc,
                   time_increment=0.0, scan_time=0.0, range_min=0.0, range_max=1.0, ranges=_f32(x))
    raise AdapterError("wrong_type", f"{what}: unsupported message type {t!r}")


def from_msg(spec: SensorSpec, msg: Any) -> tuple[np.ndarray, int | None]:
    """Read a view message: ``(values, stamp_ns)``; values float32 ``[size]`` (uint8 ``[C, H, W]`` for images),
    ``stamp_ns`` ``None`` for headerless types (Float32MultiArray; a ViewState is stamped).

    Raises:
        AdapterError: Wrong type, length, names, label, encoding or size, or NaN/Inf values.
    """
    t, f, view = spec.type, field_of(spec), spec.view
    what = f"view {view.name!r}"
    _check_type(msg, t, what)
    if t == IMAGE:
        return _image_from_msg(msg, f, view), stamp_to_ns(msg.header.stamp)
    if t == JOINT_STATE:
        raw = np.asarray(getattr(msg, f), dtype=np.float32)
        x = _vector(raw, view.size, what)
        return _ordered(x, msg.name, spec.names, what), stamp_to_ns(msg.header.stamp)
    if t == TWIST_STAMPED:
        vals = [getattr(getattr(msg.twist, vec), axis) for vec, axis in twist_parts(f)]
        return _vector(vals, view.size, what), stamp_to_ns(msg.header.stamp)
    if t == VIEW_STATE:
        frame = msg.header.frame_id
        if frame and frame != view.name:
            raise AdapterError("wrong_label", f"{what}: frame_id {frame!r}, expected {view.name!r}")
        x = _vector(np.asarray(msg.data, dtype=np.float32), view.size, what)
        return _ordered(x, msg.names, spec.names, what), stamp_to_ns(msg.header.stamp)
    if t == FLOAT32_MULTI_ARRAY:
        dims = list(msg.layout.dim)
        if dims and dims[0].label and dims[0].label != view.name:
            raise AdapterError("wrong_label", f"{what}: layout label {dims[0].label!r}, expected {view.name!r}")
        data = np.asarray(msg.data, dtype=np.float32)[int(msg.layout.data_offset):]
        return _vector(data, view.size, what), None
    if t == LASER_SCAN:
        return _vector(np.asarray(msg.ranges, dtype=np.float32), view.size, what), stamp_to_ns(msg.header.stamp)
    raise AdapterError("wrong_type", f"{what}: unsupported message type {t!r}")


def _image_to_msg(cls: type, values: Any, encoding: str, view: Any, stamp_ns: int) -> Any:
    C, H, W = (int(s) for s in view.shape)
    x = np.asarray(values)
    if x.size != C * H * W:
        raise AdapterError("wrong_size", f"image view {view.name!r}: {x.size} values, expected {C}x{H}x{W}")
    x = x.reshape(C, H, W)
    if x.dtype != np.uint8:
        if not np.isfinite(x).all():
            raise AdapterError("non_finite", f"image view {view.name!r}: NaN/Inf pixels")
        x = np.clip(np.rint(np.asarray(x, np.float64) * 255.0), 0, 255).astype(np.uint8)
    hwc = np.ascontiguousarray(x.transpose(1, 2, 0))
    return cls(header=_header(stamp_ns, view.name), height=H, width=W, encoding=encoding, is_bigendian=0,
               step=W * C, data=hwc.tobytes())


def _image_from_msg(msg: Any, encoding: str, view: Any) -> np.ndarray:
    C, H, W = (int(s) for s in view.shape)
    w = f"image view {view.name!r}"
    if msg.encoding != encoding:
        raise AdapterError("wrong_encoding", f"{w}: encoding {msg.encoding!r}, expected {encoding!r}")
    if (msg.height, msg.width) != (H, W):
        raise AdapterError("wrong_size", f"{w}: {msg.height}x{msg.width}, expected {H}x{W}")
    if msg.step < W * C or len(msg.data) < msg.step * H:
        raise AdapterError("wrong_size", f"{w}: step {msg.step}, {len(msg.data)} bytes for {H} rows of {W * C}")
    buf = np.frombuffer(bytes(msg.data), dtype=np.uint8)[: msg.step * H].reshape(H, msg.step)[:, : W * C]
    return np.ascontiguousarray(buf.reshape(H, W, C).transpose(2, 0, 1))


# ---------------------------------------------------------------------------------------------- contract topics
def observation_to_msg(obs: Any, stamp_ns: int) -> Any:
    """The simulator's full observation as a JointState (``position`` = the observation, no names)."""
    from sensor_msgs.msg import JointState

    x = np.asarray(obs, dtype=np.float32).reshape(-1)
    return JointState(header=_header(stamp_ns), position=_f64(x))


def observation_from_msg(msg: Any, size: int | None = None) -> tuple[np.ndarray, int]:
    """``(observation float32, stamp_ns)``; ``size`` (when given) is checked, as is finiteness."""
    _check_type(msg, JOINT_STATE, "observation")
    x = np.asarray(msg.position, dtype=np.float32)
    return _vector(x, len(x) if size is None else size, "observation"), stamp_to_ns(msg.header.stamp)


def action_to_msg(action: Any, stamp_ns: int) -> Any:
    """An action JointState: names hip1 knee1 hip2 knee2, ``effort`` = the motor commands, stamped with the
    tick it answers."""
    from sensor_msgs.msg import JointState

    x = _vector(action, len(ACTION_NAMES), "action")
    return JointState(header=_header(stamp_ns), name=list(ACTION_NAMES), effort=_f64(x))


class ActionMessage:
    """The action JointState of :func:`action_to_msg` as ONE reused message for a hot loop: names are set
    once, :meth:`fill` rewrites only the stamp and ``effort`` (1 us instead of 11 us here). Publish the
    returned message before the next :meth:`fill` (rclpy serialises it inside ``publish``)."""

    def __init__(self) -> None:
        from sensor_msgs.msg import JointState

        self.msg = JointState(name=list(ACTION_NAMES))

    def fill(self, action: Any, stamp_ns: int | None = None, stamp: Any = None) -> Any:
        """The message carrying ``action`` (validated like :func:`action_to_msg`), stamped ``stamp_ns``
        or with the ``builtin_interfaces/Time`` ``stamp``.

        Raises:
            AdapterError: wrong length or NaN/Inf.
        """
        x = _vector(action, len(ACTION_NAMES), "action")
        msg = self.msg
        if stamp is not None:
            msg.header.stamp = stamp
        else:
            t = msg.header.stamp
            t.sec, t.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        msg.effort = _f64(x)
        return msg


def action_from_msg(msg: Any) -> tuple[np.ndarray, int]:
    """``(action float32[4] in the order hip1 knee1 hip2 knee2, stamp_ns)`` (names, when sent, reorder)."""
    _check_type(msg, JOINT_STATE, "action")
    x = _vector(np.asarray(msg.effort, dtype=np.float32), len(ACTION_NAMES), "action")
    return _ordered(x, msg.name, ACTION_NAMES, "action"), stamp_to_ns(msg.header.stamp)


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
    v = _vector(variance, m.shape[0], "belief variance", np.float64)   # kept float64, as the belief node sends it
    m = _vector(m, m.shape[0], "belief mean")
    names = [str(n) for n in views]
    f = np.zeros(len(names), bool) if fused is None else np.asarray(fused, dtype=bool).reshape(-1)
    if f.shape[0] != len(names):
        raise AdapterError("wrong_length", f"belief: {f.shape[0]} fused flags for {len(names)} views")
    cls = get_message_class(BELIEF)
    return cls(header=_header(stamp_ns, frame_id), tick=_uint(tick, 64, "belief tick"),
               episode=_uint(episode, 32, "belief episode"), mean=_f32(m), variance=_f64(v), views=names,
               fused=f.tolist())


def belief_from_msg(msg: Any, dim: int | None = None, views: Sequence[str] | None = None) -> BeliefSample:
    """Read a belief message; ``dim`` (the latent size) and ``views`` (the scenario's view names), when given,
    are checked.

    Raises:
        AdapterError: not a Belief (``wrong_type``), mean or variance of another length, or ``fused`` not one
            flag per view (``wrong_length``), NaN/Inf (``non_finite``), other view names (``wrong_names``).
    """
    _check_type(msg, BELIEF, "belief")
    m = np.asarray(msg.mean, dtype=np.float32)
    d = len(m) if dim is None else int(dim)
    mean = _vector(m, d, "belief mean")
    var = _vector(np.asarray(msg.variance, dtype=np.float64), d, "belief variance", np.float64)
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

    return Vector3Stamped(header=_header(stamp_ns),
                          vector=Vector3(x=float(reward), y=float(episode_return), z=1.0 if done else 0.0))


def reward_from_msg(msg: Any) -> RewardSample:
    """Read a reward message (NaN/Inf rejected)."""
    _check_type(msg, "geometry_msgs/msg/Vector3Stamped", "reward")
    v = msg.vector
    _vector([v.x, v.y, v.z], 3, "reward")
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
    return cls(header=_header(event.stamp_ns), kind=kind, episode=_uint(event.index, 32, "episode index"),
               episode_return=ret, steps=steps)


def episode_from_msg(msg: Any) -> EpisodeEvent:
    """Read an episode event.

    Raises:
        AdapterError: not an EpisodeEvent (``wrong_type``), a kind that is neither START nor END (``bad_kind``),
            a NaN/Inf return (``non_finite``).
    """
    _check_type(msg, EPISODE_EVENT, "episode")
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
    view's message would have carried (:func:`to_msg`: ``frame_id`` = the view name, stamped with the tick)."""
    return _header(stamp_ns, view)


def skip_from_msg(msg: Any) -> tuple[str, int]:
    """``(view name, stamp ns)`` of a skip announcement (raises :class:`AdapterError` ``bad_frame_id`` for an
    empty frame_id)."""
    _check_type(msg, "std_msgs/msg/Header", "skipped")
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

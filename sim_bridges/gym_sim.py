"""A gymnasium simulator ticked for the ROS service, and when to tick it: the plain logic of the simulator node
(:mod:`sim_bridges.sim_node`); no rclpy node here.

:class:`GymSim` runs any gymnasium id (the views YAML's ``env``: ``BipedalWalker-v3``,
``sim_bridges.sumo.env:F2C/SumoGrid2x2-v0``, ...) episode after episode: tick 0 is episode 0's reset
observation, every :meth:`GymSim.step` one more tick, and an episode's reset observation is a tick of its own,
one after the previous episode's final observation. Ticks count from 0 across episodes and tick t is stamped
``t / tick_hz`` seconds of sim time, so sim time never goes back. A simulator that reports its own clock
(``info["sim_time"]``, seconds since its reset: SUMO's) must advance it by exactly ``1 / tick_hz`` per step (the
scenario's ``tick_hz`` is its step length), or the step fails naming both.

Observations: a flat ``Box`` observation is the tick's ``observation`` as it is (float32). A ``Dict`` observation
(a simulator whose views include images, :mod:`sim_bridges.metaworld.env`) is split: each image view of the
scenario (``image_views``: its key, a uint8 ``[C, H, W]`` entry) becomes one of the tick's ``images`` (the
simulator node publishes each as ``sensor_msgs/Image`` on its ground-truth topic, which that view's camera sensor
reads), and the other entries (Metaworld's ``gripper``), flattened in the space's order, are the ``observation``
(the vector remainder, what vector views' ``indices`` point into).

Actions (:meth:`GymSim.check_action`, the rule of :meth:`f2c_core.actions.ActionEncoding.check`): a ``Box``
action is the right number of finite floats, clipped to the box when applied; a ``MultiDiscrete`` action is one
integer per component in ``[0, nvec)`` (SUMO: the next green phase 0-3 of each junction). Anything else raises
:class:`f2c_core.actions.InvalidAction`; :class:`SimDriver` then rejects the action (counted by reason), so it
never answers a tick.

:class:`SimDriver` decides when to step and with which action: ``lockstep`` (wait for the action stamped with
the current tick, hold the last applied one after a timeout) or ``free`` (step on the wall clock with the
latest action). :func:`tick_messages` lists one tick's messages in publication order, made by the contract's
codecs (:class:`TickCodecs`, :mod:`f2c_ros.wire.contract`).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from f2c_core.actions import ActionEncoding, InvalidAction
from f2c_ros.scenario import stamp_ns_of_tick
from f2c_ros.wire.contract import ClockCodec, EpisodeCodec, EpisodeEvent, ObservationCodec, RewardCodec

__all__ = ["SIM_TIME_TOLERANCE_S", "GymSim", "ObservationSplit", "SimDriver", "SimTick", "TickCodecs", "tick_messages"]

SIM_TIME_TOLERANCE_S = 1e-6
"""How far a simulator's own clock (``info["sim_time"]``) may be from ``step / tick_hz``."""


@dataclass(frozen=True)
class SimTick:
    """What the simulator produced at one tick.

    Attributes:
        tick: Global tick number (0, 1, ... across episodes).
        stamp_ns: Sim time of the tick (tick / tick_hz), nanoseconds.
        episode: Episode index (0-based; reset with seed + episode).
        step: Step within the episode (0 = the reset observation).
        observation: The flat observation (float32; the sensors cut their views out of it); for a ``Dict``
            simulator its non-image entries, flattened (:class:`ObservationSplit`).
        reward: Reward of the step that led here (0 at a reset tick).
        episode_return: Sum of the episode's rewards so far.
        terminated, truncated: Gymnasium's flags for this tick.
        images: Image view name -> its ground-truth frame, uint8 ``[C, H, W]`` (empty for a flat simulator).
    """

    tick: int
    stamp_ns: int
    episode: int
    step: int
    observation: np.ndarray
    reward: float = 0.0
    episode_return: float = 0.0
    terminated: bool = False
    truncated: bool = False
    images: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def start(self) -> bool:
        """First tick of an episode."""
        return self.step == 0

    @property
    def done(self) -> bool:
        """Last tick of an episode."""
        return self.terminated or self.truncated


class ObservationSplit:
    """A simulator observation -> ``(observation float32 [N], images {view: uint8 [C, H, W]})`` (module docstring).

    Args:
        space: The simulator's observation space: a flat ``Box`` (no image views allowed) or a ``Dict`` holding
            every image view under its name.
        image_views: The scenario's image views (:class:`f2c_core.views.ViewSpec` of kind ``image``).

    Raises:
        ValueError: An image view the observation does not hold as a uint8 ``Box`` of the view's shape.
    """

    def __init__(self, space: Any, image_views: Sequence[Any] = ()) -> None:
        from gymnasium import spaces

        self.image_views = [v.name for v in image_views]
        self.dict = isinstance(space, spaces.Dict)
        if not self.dict:
            if self.image_views:
                raise ValueError(f"image views {self.image_views} need a Dict observation holding them; the "
                                 f"simulator's is {space}")
            self.rest: list[str] = []
            return
        for v in image_views:
            box = space.spaces.get(v.name)
            if not (isinstance(box, spaces.Box) and box.dtype == np.uint8 and tuple(box.shape) == tuple(v.shape)):
                raise ValueError(f"image view {v.name!r}: the simulator's observation has {box} there, not a uint8 "
                                 f"Box of shape {list(v.shape)} (keys: {list(space.spaces)})")
        self.rest = [k for k in space.spaces if k not in self.image_views]
        """The Dict entries that make the flat observation, in the space's order."""

    def __call__(self, obs: Any) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        if not self.dict:
            return np.asarray(obs, np.float32), {}
        flat = [np.asarray(obs[k], np.float32).reshape(-1) for k in self.rest]
        vec = np.concatenate(flat) if flat else np.zeros(0, np.float32)
        return vec, {n: np.ascontiguousarray(obs[n], dtype=np.uint8) for n in self.image_views}


class GymSim:
    """A gymnasium simulator, ticked by :meth:`start` / :meth:`step`; no ROS.

    Args:
        env_id: Gymnasium id (``module:id`` imports the module first, which registers the id).
        tick_hz: Ticks per second of sim time (stamps; one env step = ``1 / tick_hz`` s).
        seed: Episode k is reset with ``seed + k``.
        episodes: Stop after this many episodes (0 = never).
        max_episode_steps: Truncation limit per episode.
        action_dim: The scenario's ``action_dim`` (a ``Box`` action's size, or a multi-discrete action's one-hot
            size ``sum(nvec)``), checked against the env.
        action_nvec: The scenario's ``action_nvec`` (None: a ``Box`` action), checked against the env.
        env_kwargs: The simulator's constructor arguments (``gym.make`` keywords; Metaworld's ``task``).
        image_views: The scenario's image views: split out of a ``Dict`` observation into the ticks' ``images``
            (:class:`ObservationSplit`).

    Raises:
        ValueError: The env's action space is not the scenario's, or its observation lacks an image view.
    """

    def __init__(self, env_id: str, tick_hz: float, seed: int = 0, episodes: int = 0, max_episode_steps: int = 1600,
                 action_dim: int = 4, action_nvec: tuple[int, ...] | None = None,
                 env_kwargs: Mapping[str, Any] | None = None, image_views: Sequence[Any] = ()) -> None:
        import gymnasium as gym

        self.env = gym.make(env_id, max_episode_steps=int(max_episode_steps), **dict(env_kwargs or {}))
        try:
            self.split = ObservationSplit(self.env.observation_space, image_views)
        except ValueError as err:
            self.env.close()
            raise ValueError(f"{env_id}: {err}") from None
        space = self.env.action_space
        try:
            self.encoding = ActionEncoding.from_space(space)
        except (TypeError, ValueError) as err:
            self.env.close()
            raise ValueError(f"{env_id}: {err}") from None
        nvec = None if action_nvec is None else tuple(int(n) for n in action_nvec)
        if self.encoding.dim != int(action_dim) or self.encoding.nvec != nvec:
            self.env.close()
            want = f"MultiDiscrete({list(nvec)})" if nvec else f"Box of shape ({action_dim},)"
            raise ValueError(f"{env_id} has actions {space}, the scenario says {want}")
        self.env_id = env_id
        self.tick_hz = float(tick_hz)
        self.seed = int(seed)
        self.episodes = int(episodes)
        self.action_dim = int(action_dim)
        self.discrete = self.encoding.discrete
        self.low = None if self.discrete else space.low.astype(np.float32)
        self.high = None if self.discrete else space.high.astype(np.float32)
        self.returns: list[float] = []
        self.lengths: list[int] = []
        self.finished = False
        self.tick = -1
        self.episode = -1
        self.current: SimTick | None = None
        self._sim_time0: float | None = None   # the env's own clock at the episode's reset, when it has one

    @property
    def action_size(self) -> int:
        """Number of values of an action (``len(nvec)`` for a multi-discrete one)."""
        return self.encoding.raw_shape[0]

    def zero_action(self) -> np.ndarray:
        """The action held before any arrived: zeros (a multi-discrete action's category 0 everywhere)."""
        return np.zeros(self.action_size, np.int64 if self.discrete else np.float32)

    def check_action(self, action: Any) -> np.ndarray:
        """An action as the env takes it (float32 for a Box, int64 for a MultiDiscrete), or
        :class:`f2c_core.actions.InvalidAction` (``wrong_length``, ``non_finite``, ``not_integer``, ``out_of_range``,
        ``malformed``). Pass a multi-discrete action at the precision it arrived in (the wire's float64)."""
        return self.encoding.check(action)

    def _stamp(self) -> int:
        return stamp_ns_of_tick(self.tick, self.tick_hz)

    def _reset(self) -> SimTick:
        self.episode += 1
        self.tick += 1
        obs, info = self.env.reset(seed=self.seed + self.episode)
        self._sim_time0 = info.get("sim_time")
        vec, images = self.split(obs)
        self.current = SimTick(self.tick, self._stamp(), self.episode, 0, vec, images=images)
        return self.current

    def _check_sim_time(self, info: dict[str, Any], step: int) -> None:
        if self._sim_time0 is None or "sim_time" not in info:
            return
        went = float(info["sim_time"]) - float(self._sim_time0)
        if abs(went - step / self.tick_hz) > SIM_TIME_TOLERANCE_S:
            raise RuntimeError(f"{self.env_id}: after {step} steps its clock moved {went:g} s, but the scenario's "
                               f"tick_hz {self.tick_hz:g} says {step / self.tick_hz:g} s (set tick_hz to 1 / the "
                               "simulator's step length)")

    def start(self) -> SimTick:
        """Reset episode 0 (seed ``seed``) at tick 0."""
        if self.current is not None:
            raise RuntimeError("GymSim.start() called twice")
        return self._reset()

    def step(self, action: Any) -> SimTick | None:
        """Apply ``action`` (checked by :meth:`check_action`; a Box action clipped to the box) and return the next
        tick; after an episode's last tick, reset the next episode instead (the action is discarded), or return
        ``None`` when all episodes are done."""
        cur = self.current
        if cur is None:
            raise RuntimeError("call GymSim.start() first")
        if self.finished:
            return None
        if cur.done:
            self.returns.append(cur.episode_return)
            self.lengths.append(cur.step)
            if self.episodes and len(self.returns) >= self.episodes:
                self.finished = True
                return None
            return self._reset()
        a = self.check_action(action)
        if not self.discrete:
            a = np.clip(a, self.low, self.high)
        obs, reward, terminated, truncated, info = self.env.step(a)
        self._check_sim_time(info, cur.step + 1)
        self.tick += 1
        r = float(reward)
        vec, images = self.split(obs)
        self.current = SimTick(self.tick, self._stamp(), cur.episode, cur.step + 1, vec, r, cur.episode_return + r,
                               bool(terminated), bool(truncated), images)
        return self.current

    def close(self) -> None:
        """Close the gymnasium env."""
        self.env.close()


@dataclass
class TickCodecs:
    """The codecs of the simulator's messages (:mod:`f2c_ros.wire.contract`); their counters count what the
    simulator sent and refused. The observation codec takes any size (a simulator's flat observation, or a Dict
    simulator's vector remainder); its messages are built (``rclpy`` serialises them)."""

    clock: ClockCodec = field(default_factory=ClockCodec)
    episode: EpisodeCodec = field(default_factory=EpisodeCodec)
    observation: ObservationCodec = field(default_factory=ObservationCodec)
    reward: RewardCodec = field(default_factory=RewardCodec)


def tick_messages(t: SimTick, encode_image: Callable[[str, np.ndarray, int], Any] | None = None,
                  codecs: TickCodecs | None = None) -> list[tuple[str, Any]]:
    """The messages of one tick, in publication order, as ``(topic role, message)``; the role is a field
    name of :class:`f2c_ros.scenario.Topics` (``clock``, ``episode``, ``observation``, ``reward``), or
    ``camera:<view>`` for an image view's ground-truth frame (:meth:`f2c_ros.scenario.Topics.camera_topic`), made by
    ``encode_image(view, frame, stamp_ns)`` (the view's image codec; required when the tick has images). The frames
    come right before the observation. ``codecs`` encode the rest (default: a fresh :class:`TickCodecs`).

    Raises:
        AdapterError: a message the codecs refuse (a NaN/Inf observation or reward, a stamp out of range).
    """
    c = codecs if codecs is not None else TickCodecs()
    out: list[tuple[str, Any]] = [("clock", c.clock.encode(t.stamp_ns))]
    if t.start:
        out.append(("episode", c.episode.encode(EpisodeEvent("start", t.episode, t.stamp_ns))))
    if t.images:
        if encode_image is None:
            raise ValueError(f"tick {t.tick} has images {list(t.images)}: pass encode_image")
        out.extend((f"camera:{name}", encode_image(name, frame, t.stamp_ns)) for name, frame in t.images.items())
    out.append(("observation", c.observation.encode(t.observation, t.stamp_ns)))
    out.append(("reward", c.reward.encode(t.reward, t.episode_return, t.done, t.stamp_ns)))
    if t.done:
        out.append(("episode", c.episode.encode(EpisodeEvent("end", t.episode, t.stamp_ns, t.episode_return, t.step))))
    return out


class SimDriver:
    """When to step and with which action (lockstep or free-running); no ROS, wall times passed in.

    Args:
        sim: The simulator.
        mode: ``lockstep`` or ``free``.
        real_time_factor: Free mode: sim seconds per wall second.
        action_timeout_s: Lockstep: wall seconds to wait for the current tick's action.
        start_resends: Lockstep: how many times the run's first tick is re-sent (:meth:`resend`) when it
            goes unanswered for ``action_timeout_s``, before the driver steps on with the held action.
    """

    def __init__(self, sim: GymSim, mode: str = "lockstep", real_time_factor: float = 1.0,
                 action_timeout_s: float = 0.5, start_resends: int = 3) -> None:
        if mode not in ("lockstep", "free"):
            raise ValueError(f"mode must be 'lockstep' or 'free', got {mode!r}")
        self.sim = sim
        self.mode = mode
        self.period_s = 1.0 / (sim.tick_hz * float(real_time_factor))
        self.timeout_s = float(action_timeout_s)
        self.current: SimTick | None = None
        self.last_action = sim.zero_action()     # applied last (held on timeout)
        self.latest_action = sim.zero_action()   # received last (free mode)
        self._answer: np.ndarray | None = None  # lockstep: the action stamped with the current tick
        self._deadline = 0.0
        self.timeouts = 0
        self.start_resends = int(start_resends)
        self.resent = 0
        """How many times the run's first tick was re-sent (:meth:`resend`)."""
        self.late_actions = 0
        self.early_actions = 0
        self.answered = 0
        self.rejected: dict[str, int] = {}
        """Actions :meth:`GymSim.check_action` refused, by reason (they answer no tick)."""

    @property
    def finished(self) -> bool:
        """All episodes are done."""
        return self.sim.finished

    def start(self, now: float) -> SimTick:
        """Tick 0; ``now`` is the wall time (``time.monotonic()``)."""
        self.current = self.sim.start()
        self._deadline = now + (self.timeout_s if self.mode == "lockstep" else self.period_s)
        return self.current

    def on_action(self, action: Any, stamp_ns: int) -> str:
        """Take an action message's values; returns ``accepted``, ``late``, ``early`` (lockstep), ``latest`` (free)
        or ``rejected`` (:meth:`GymSim.check_action` refused it: counted in :attr:`rejected`, nothing changes)."""
        try:
            action = self.sim.check_action(action)
        except InvalidAction as err:
            self.rejected[err.reason] = self.rejected.get(err.reason, 0) + 1
            return "rejected"
        self.latest_action = action
        if self.mode == "free":
            return "latest"
        cur = self.current
        if cur is None or stamp_ns < cur.stamp_ns or (stamp_ns == cur.stamp_ns and self._answer is not None):
            self.late_actions += 1
            return "late"
        if stamp_ns > cur.stamp_ns:
            self.early_actions += 1
            return "early"
        self._answer = action
        return "accepted"

    def wait_s(self, now: float) -> float:
        """Wall seconds until :meth:`due` (0 when due now)."""
        if self.current is None or self.finished:
            return 0.0
        if self.mode == "lockstep" and self._answer is not None:
            return 0.0
        return max(0.0, self._deadline - now)

    def due(self, now: float) -> bool:
        """True when the next step should be taken now."""
        return self.current is not None and not self.finished and self.wait_s(now) <= 0.0

    def resend(self, now: float) -> bool:
        """Lockstep, :meth:`due` after a wait with no answer: True (and a new deadline) when the current tick
        is the run's first one and fewer than ``start_resends`` re-sends were made, i.e. the caller re-publishes
        the tick instead of calling :meth:`advance`. Why: discovery is asymmetric. The simulator sees a node's
        subscription before that node has matched the simulator's publisher, and a volatile subscriber then
        loses the first messages. A belief node that missed tick 0 would fuse from tick 1 and the episode would
        not be the in-process one. A node that did get the tick ignores the copy (same stamp)."""
        if (self.mode != "lockstep" or not self.due(now) or self._answer is not None or self.current.tick != 0
                or self.resent >= self.start_resends):
            return False
        self.resent += 1
        self._deadline = now + self.timeout_s
        return True

    def advance(self, now: float) -> tuple[SimTick | None, bool]:
        """Step with the answer (lockstep), the held action (lockstep timeout) or the latest action (free).

        Returns:
            (the new tick or ``None`` when finished, whether this step followed a lockstep timeout)
        """
        timed_out = False
        if self.mode == "lockstep":
            if self._answer is not None:
                action = self._answer
                self.answered += 1
            else:
                action = self.last_action
                timed_out = True
                self.timeouts += 1
            self._answer = None
            self._deadline = now + self.timeout_s
        else:
            action = self.latest_action
            self._deadline += self.period_s
            if now - self._deadline > self.period_s:  # fell behind by more than a tick: do not race to catch up
                self._deadline = now + self.period_s
        self.last_action = action
        self.current = self.sim.step(action)
        return self.current, timed_out

"""``f2c-sim``: BipedalWalker-v3 as a ROS 2 node that is the clock (``python -m sim_bridges.bipedal.node``).

Per the scenario contract (``config/bipedal_ros.yaml``), at every tick the node publishes, in this order:

1. ``/clock`` (rosgraph_msgs/Clock): sim time = tick / tick_hz. Ticks count from 0 across episodes (sim time
   never goes back); an episode's reset observation is a tick of its own, one tick after the previous
   episode's final observation.
2. the episode START event (f2c_msgs/EpisodeEvent: kind START, episode n, stamped with the tick), at an
   episode's first tick.
3. the observation (sensor_msgs/JointState, position = the 24 floats, header.stamp = the tick).
4. the reward (geometry_msgs/Vector3Stamped: x the step's reward, y the return so far, z 1 at the episode's
   last tick; 0, 0, 0 at a reset tick).
5. the episode END event (kind END, episode n, ``episode_return`` the return, ``steps`` the episode's length)
   at an episode's last tick (terminated or truncated).

It subscribes to the action topic (JointState, effort = hip1 knee1 hip2 knee2 in [-1, 1], stamped with
the tick it answers) and applies it to the next step. Modes:

* ``lockstep``: after publishing tick t it waits for an action stamped exactly t; after
  ``action_timeout_s`` wall seconds it holds the last applied action, logs a warning and counts a
  timeout. Late (older stamp) and early (newer stamp) actions are ignored and counted. The final tick of
  an episode is answered like any other; its action is discarded and the next episode is reset.
* ``free``: steps every 1 / (tick_hz * real_time_factor) wall seconds with the latest action received.

Episode k is reset with ``seed + k`` and truncated at ``max_episode_steps``; after ``episodes`` episodes
(0 = until stopped) the node prints the returns and exits. Before tick 0 it waits (at most
``start_wait_s``) until the observation topic has ``min_subscribers`` subscriptions, ``/clock`` and the
episode topic ``min_clock_subscribers`` (the belief node, the recorder) and, in lockstep, the action topic
a publisher, then ``start_delay_s`` more, so that the sensors, the belief node and the policy see tick 0
(a belief node that misses tick 0 misses the episode's START and the first tick: its beliefs, the policy's
actions and the return then differ from the in-process evaluation).

Structure: :class:`BipedalSim` (the simulator, no ROS) and :class:`SimDriver` (when to step, which action,
timeouts; no ROS) hold the logic; :class:`BipedalSimNode` is the thin rclpy node. No executor timers: the
node drives the driver from a ``spin_once`` loop (callbacks stay responsive, no thread, works with the
EventsExecutor whose timers misbehave in the 7.1.6 wheels, see :mod:`f2c_ros.bags.recorder`).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from rclpy.node import Node

from f2c_ros.nodes.node_main import StopFlag, node_parser, run_node
from f2c_ros.scenario import (
    SCENARIO_DOC,
    Scenario,
    declare_scenario_parameters,
    episode_qos,
    qos_profile,
    stamp_ns_of_tick,
)
from f2c_ros.wire import adapters

__all__ = ["BipedalSim", "BipedalSimNode", "SimDriver", "SimTick", "main", "parameter_table", "tick_messages"]


# ---------------------------------------------------------------------------------------------- plain logic
@dataclass(frozen=True)
class SimTick:
    """What the simulator produced at one tick.

    Attributes:
        tick: Global tick number (0, 1, ... across episodes).
        stamp_ns: Sim time of the tick (tick / tick_hz), nanoseconds.
        episode: Episode index (0-based; reset with seed + episode).
        step: Step within the episode (0 = the reset observation).
        observation: The 24-float observation.
        reward: Reward of the step that led here (0 at a reset tick).
        episode_return: Sum of the episode's rewards so far.
        terminated, truncated: Gymnasium's flags for this tick.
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

    @property
    def start(self) -> bool:
        """First tick of an episode."""
        return self.step == 0

    @property
    def done(self) -> bool:
        """Last tick of an episode."""
        return self.terminated or self.truncated


class BipedalSim:
    """The gymnasium simulator, ticked by :meth:`start` / :meth:`step`; no ROS.

    Args:
        env_id: Gymnasium id.
        tick_hz: Ticks per second of sim time (stamps).
        seed: Episode k is reset with ``seed + k``.
        episodes: Stop after this many episodes (0 = never).
        max_episode_steps: Truncation limit per episode.
        action_dim: Size of the action (checked against the env).
    """

    def __init__(self, env_id: str = "BipedalWalker-v3", tick_hz: float = 50.0, seed: int = 0, episodes: int = 0,
                 max_episode_steps: int = 1600, action_dim: int = 4) -> None:
        import gymnasium as gym

        self.env = gym.make(env_id, max_episode_steps=int(max_episode_steps))
        if self.env.action_space.shape != (action_dim,):
            raise ValueError(f"{env_id} has actions of shape {self.env.action_space.shape}, expected ({action_dim},)")
        self.tick_hz = float(tick_hz)
        self.seed = int(seed)
        self.episodes = int(episodes)
        self.action_dim = int(action_dim)
        self.low = self.env.action_space.low.astype(np.float32)
        self.high = self.env.action_space.high.astype(np.float32)
        self.returns: list[float] = []
        self.lengths: list[int] = []
        self.finished = False
        self.tick = -1
        self.episode = -1
        self.current: SimTick | None = None

    def _stamp(self) -> int:
        return stamp_ns_of_tick(self.tick, self.tick_hz)

    def _reset(self) -> SimTick:
        self.episode += 1
        self.tick += 1
        obs, _ = self.env.reset(seed=self.seed + self.episode)
        self.current = SimTick(self.tick, self._stamp(), self.episode, 0, np.asarray(obs, np.float32))
        return self.current

    def start(self) -> SimTick:
        """Reset episode 0 (seed ``seed``) at tick 0."""
        if self.current is not None:
            raise RuntimeError("BipedalSim.start() called twice")
        return self._reset()

    def step(self, action: Any) -> SimTick | None:
        """Apply ``action`` (clipped to [-1, 1]) and return the next tick; after an episode's last tick, reset
        the next episode instead (the action is discarded), or return ``None`` when all episodes are done."""
        cur = self.current
        if cur is None:
            raise RuntimeError("call BipedalSim.start() first")
        if self.finished:
            return None
        if cur.done:
            self.returns.append(cur.episode_return)
            self.lengths.append(cur.step)
            if self.episodes and len(self.returns) >= self.episodes:
                self.finished = True
                return None
            return self._reset()
        a = np.clip(np.asarray(action, np.float32).reshape(self.action_dim), self.low, self.high)
        obs, reward, terminated, truncated, _ = self.env.step(a)
        self.tick += 1
        r = float(reward)
        self.current = SimTick(self.tick, self._stamp(), cur.episode, cur.step + 1, np.asarray(obs, np.float32), r,
                               cur.episode_return + r, bool(terminated), bool(truncated))
        return self.current

    def close(self) -> None:
        """Close the gymnasium env."""
        self.env.close()


def tick_messages(t: SimTick) -> list[tuple[str, Any]]:
    """The messages of one tick, in publication order, as ``(topic role, message)``; the role is a field
    name of :class:`f2c_ros.scenario.Topics` (``clock``, ``episode``, ``observation``, ``reward``)."""
    out: list[tuple[str, Any]] = [("clock", adapters.clock_to_msg(t.stamp_ns))]
    if t.start:
        out.append(("episode", adapters.episode_to_msg(adapters.EpisodeEvent("start", t.episode, t.stamp_ns))))
    out.append(("observation", adapters.observation_to_msg(t.observation, t.stamp_ns)))
    out.append(("reward", adapters.reward_to_msg(t.reward, t.episode_return, t.done, t.stamp_ns)))
    if t.done:
        out.append(("episode", adapters.episode_to_msg(
            adapters.EpisodeEvent("end", t.episode, t.stamp_ns, t.episode_return, t.step))))
    return out


class SimDriver:
    """When to step and with which action (lockstep or free-running); no ROS, wall times passed in.

    Args:
        sim: The simulator.
        mode: ``lockstep`` or ``free``.
        real_time_factor: Free mode: sim seconds per wall second.
        action_timeout_s: Lockstep: wall seconds to wait for the current tick's action.
    """

    def __init__(self, sim: BipedalSim, mode: str = "lockstep", real_time_factor: float = 1.0,
                 action_timeout_s: float = 0.5) -> None:
        if mode not in ("lockstep", "free"):
            raise ValueError(f"mode must be 'lockstep' or 'free', got {mode!r}")
        self.sim = sim
        self.mode = mode
        self.period_s = 1.0 / (sim.tick_hz * float(real_time_factor))
        self.timeout_s = float(action_timeout_s)
        self.current: SimTick | None = None
        self.last_action = np.zeros(sim.action_dim, np.float32)   # applied last (held on timeout)
        self.latest_action = np.zeros(sim.action_dim, np.float32)  # received last (free mode)
        self._answer: np.ndarray | None = None  # lockstep: the action stamped with the current tick
        self._deadline = 0.0
        self.timeouts = 0
        self.late_actions = 0
        self.early_actions = 0
        self.answered = 0

    @property
    def finished(self) -> bool:
        """All episodes are done."""
        return self.sim.finished

    def start(self, now: float) -> SimTick:
        """Tick 0; ``now`` is the wall time (``time.monotonic()``)."""
        self.current = self.sim.start()
        self._deadline = now + (self.timeout_s if self.mode == "lockstep" else self.period_s)
        return self.current

    def on_action(self, action: np.ndarray, stamp_ns: int) -> str:
        """Take an action message; returns ``accepted``, ``late``, ``early`` (lockstep) or ``latest`` (free)."""
        action = np.asarray(action, np.float32)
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


# ---------------------------------------------------------------------------------------------- parameters

def parameter_table(scen: Scenario) -> list[tuple[str, Any, str]]:
    """``(name, default, description)`` of every ROS parameter; defaults come from ``scen``."""
    s = scen.sim
    return [
        ("scenario", str(scen.path), SCENARIO_DOC),
        ("mode", s.mode, "lockstep (wait for each tick's action, reproducible) or free (wall-clock stepping)"),
        ("real_time_factor", s.real_time_factor, "free mode: sim seconds per wall second"),
        ("action_timeout_s", s.action_timeout_s, "lockstep: wall seconds to wait for a tick's action, then hold "
                                                 "the last action (warned and counted)"),
        ("seed", s.seed, "episode k is reset with seed + k"),
        ("episodes", s.episodes, "stop after this many episodes (0 = until stopped)"),
        ("max_episode_steps", s.max_episode_steps, "truncate an episode after this many steps"),
        ("min_subscribers", len(scen.sensors), "before tick 0, wait until the observation topic has this many "
                                               "subscriptions (the sensors)"),
        ("min_clock_subscribers", 1, "before tick 0, wait until /clock and the episode topic have this many "
                                     "subscriptions (the belief node; the recorder when recording)"),
        ("start_wait_s", 30.0, "longest wall wait for the graph before tick 0 (then start anyway, with a warning)"),
        ("start_delay_s", 0.5, "extra wall seconds once the graph is ready (discovery settles both ways)"),
        ("executor", "events", "rclpy executor: events (EventsExecutor) or single (SingleThreadedExecutor)"),
    ]


# ---------------------------------------------------------------------------------------------- rclpy node


class BipedalSimNode(Node):
    """Thin rclpy node: parameters, publishers, the action subscription, and :meth:`run`'s spin loop.

    Args:
        node_name: ROS node name.
        context: rclpy context (default one when ``None``).
    """

    def __init__(self, node_name: str = "f2c_sim", context: Any = None) -> None:
        super().__init__(node_name, context=context)
        scen, values = declare_scenario_parameters(self, parameter_table)
        replace(scen.sim, **{k: values[k] for k in ("mode", "real_time_factor", "action_timeout_s", "seed",
                                                     "episodes", "max_episode_steps")}).check("parameters")
        self.scenario = scen
        self.params = values
        self.sim = BipedalSim(scen.sim.env_id, scen.tick_hz, values["seed"], values["episodes"],
                              values["max_episode_steps"], scen.sim.action_dim)
        self.driver = SimDriver(self.sim, values["mode"], values["real_time_factor"], values["action_timeout_s"])
        t = scen.topics
        reliable = qos_profile("reliable")
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        clock_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # matches best-effort subscribers too
        self.pubs = {
            "clock": self.create_publisher(Clock, t.clock, clock_qos),
            "observation": self.create_publisher(adapters.get_message_class(adapters.JOINT_STATE), t.observation,
                                                 reliable),
            "reward": self.create_publisher(adapters.get_message_class("geometry_msgs/msg/Vector3Stamped"), t.reward,
                                            reliable),
            "episode": self.create_publisher(adapters.get_message_class(adapters.EPISODE_EVENT), t.episode,
                                             episode_qos()),
        }
        self.action_sub = self.create_subscription(adapters.get_message_class(adapters.JOINT_STATE), t.action,
                                                   self._on_action, reliable)
        self.rejected_actions = 0

    def _on_action(self, msg: Any) -> None:
        try:
            action, stamp_ns = adapters.action_from_msg(msg)
        except adapters.AdapterError as err:
            self.rejected_actions += 1
            self.get_logger().warning(f"rejected action ({err.reason}): {err}")
            return
        self.driver.on_action(action, stamp_ns)

    def publish_tick(self, tick: SimTick) -> None:
        """Publish one tick's messages (see the module docstring for the order)."""
        for role, msg in tick_messages(tick):
            self.pubs[role].publish(msg)
        if tick.done:
            why = "terminated" if tick.terminated else "truncated"
            print(f"f2c-sim: episode {tick.episode} return {tick.episode_return:.3f} steps {tick.step} ({why})",
                  flush=True)

    def wait_for_graph(self, executor: Any, stop: StopFlag) -> None:
        """Wait (spinning) until subscribers/publishers are there, at most ``start_wait_s``."""
        need_subs = int(self.params["min_subscribers"])
        need_clock = int(self.params["min_clock_subscribers"])
        need_action = self.driver.mode == "lockstep"
        deadline = time.monotonic() + float(self.params["start_wait_s"])
        next_log = time.monotonic() + 5.0

        def counts() -> str:
            return (f"{self.pubs['observation'].get_subscription_count()}/{need_subs} observation subscribers, "
                    f"{self.pubs['clock'].get_subscription_count()}/{need_clock} /clock and "
                    f"{self.pubs['episode'].get_subscription_count()}/{need_clock} episode subscribers"
                    + (f", {self.action_sub.get_publisher_count()}/1 action publishers" if need_action else ""))

        def ready() -> bool:
            return (self.pubs["observation"].get_subscription_count() >= need_subs
                    and self.pubs["clock"].get_subscription_count() >= need_clock
                    and self.pubs["episode"].get_subscription_count() >= need_clock
                    and (not need_action or self.action_sub.get_publisher_count() >= 1))

        while not stop and not ready():
            now = time.monotonic()
            if now >= deadline:
                self.get_logger().warning(
                    f"starting without a complete graph after {self.params['start_wait_s']} s: {counts()}")
                return
            if now >= next_log:
                next_log = now + 5.0
                self.get_logger().info(f"waiting for the graph: {counts()}")
            executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + float(self.params["start_delay_s"])
        while not stop and time.monotonic() < end:
            executor.spin_once(timeout_sec=max(0.0, min(0.05, end - time.monotonic())))

    def run(self, executor: Any, stop: StopFlag) -> None:
        """Wait for the graph, then tick until all episodes are done or ``stop`` is set."""
        self.wait_for_graph(executor, stop)
        if stop:
            return
        d = self.driver
        self.get_logger().info(f"{d.mode} at {self.scenario.tick_hz:g} Hz sim time, seed {self.sim.seed}, "
                               f"episodes {self.sim.episodes or 'unlimited'}")
        self.publish_tick(d.start(time.monotonic()))
        while not stop and not d.finished:
            executor.spin_once(timeout_sec=min(d.wait_s(time.monotonic()), 0.1))
            now = time.monotonic()
            while not stop and d.due(now):
                waited = d.current.tick if d.current is not None else -1
                tick, timed_out = d.advance(now)
                if timed_out:
                    self.get_logger().warning(f"no action for tick {waited} within {d.timeout_s} s: held the last "
                                              f"action ({d.timeouts} timeouts so far)")
                if tick is not None:
                    self.publish_tick(tick)
                now = time.monotonic()

    def close(self) -> None:
        """Close the simulator (called by the node runner after spinning)."""
        self.sim.close()

    def summary(self) -> str:
        """One line: episodes, returns, lockstep counters."""
        d, s = self.driver, self.sim
        mean = f"{np.mean(s.returns):.3f}" if s.returns else "n/a"
        return (f"f2c-sim: {len(s.returns)} episodes, returns {[round(r, 3) for r in s.returns]}, mean {mean}; "
                f"ticks {s.tick + 1}, answered {d.answered}, timeouts {d.timeouts}, late {d.late_actions}, "
                f"early {d.early_actions}, rejected {self.rejected_actions}")


# ---------------------------------------------------------------------------------------------- command line
def build_parser(ros_argv: Sequence[str]) -> argparse.ArgumentParser:
    """``--help`` text: what the node does and its ROS parameters with their defaults."""
    return node_parser(
        "f2c-sim",
        "BipedalWalker-v3 simulator node: publishes /clock, the observation, reward and episode events of the "
        "scenario contract and applies the actions it receives (lockstep or free).",
        "f2c-sim --ros-args -p episodes:=2 -p mode:=free", parameter_table, ros_argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``f2c-sim``; returns the exit status (0 after the episodes or on SIGINT/SIGTERM)."""
    return run_node("f2c-sim", lambda ros_argv: BipedalSimNode(), build_parser, argv)


if __name__ == "__main__":
    sys.exit(main())

"""The simulator node: any gymnasium simulator of a scenario as the ROS 2 node that is the clock
(``python -m sim_bridges.sim_node --ros-args -p scenario:=config/sumo_ros.yaml``).

The simulator is the views YAML's ``env`` (BipedalWalker-v3, the SUMO grid, a Metaworld task, ...); ``f2c-sim``
(:mod:`sim_bridges.bipedal.node`), ``f2c-sim-sumo`` (:mod:`sim_bridges.sumo.node`) and ``f2c-sim-metaworld``
(:mod:`sim_bridges.metaworld.node`, plus its ``task`` parameter: ``env_parameters``) are this node with their
scenario as the default. Per the scenario contract (``config/bipedal_ros.yaml``, ``config/sumo_ros.yaml``,
``config/metaworld_ros.yaml``), at every tick the node publishes, in this order:

1. ``/clock`` (rosgraph_msgs/Clock): sim time = tick / tick_hz (BipedalWalker 50 Hz: 20 ms per tick; SUMO 0.2 Hz:
   one env step = 5 simulated seconds, so tick t is at t * 5 s). Ticks count from 0 across episodes (sim time
   never goes back); an episode's reset observation is a tick of its own, one tick after the previous
   episode's final observation.
2. the episode START event (f2c_msgs/EpisodeEvent: kind START, episode n, stamped with the tick), at an
   episode's first tick.
3. the ground-truth frame of each image view (sensor_msgs/Image rgb8, header.stamp = the tick, frame_id = the
   view, on ``topics.camera/<view>``, reliable; :mod:`f2c_ros.wire.codecs.image`), when the simulator's
   observation is a Dict holding image views (Metaworld's cameras): its camera sensor reads that topic; then
   the observation (sensor_msgs/JointState, position = the flat observation, or a Dict simulator's non-image
   entries flattened: Metaworld's gripper; header.stamp = the tick).
4. the reward (geometry_msgs/Vector3Stamped: x the step's reward, y the return so far, z 1 at the episode's
   last tick; 0, 0, 0 at a reset tick).
5. the episode END event (kind END, episode n, ``episode_return`` the return, ``steps`` the episode's length)
   at an episode's last tick (terminated or truncated).

It subscribes to the action topic (sensor_msgs/JointState, ``name`` = the scenario's ``action.names``, ``effort``
= one float per name, stamped with the tick it answers) and applies it to the next step: a Box action clipped
to the env's box; a multi-discrete action (SUMO: each junction's next green phase) must be integers in
``[0, nvec)`` as floats, else it is rejected and counted (:meth:`sim_bridges.gym_sim.GymSim.check_action`) and
answers nothing. Modes:

* ``lockstep``: after publishing tick t it waits for an action stamped exactly t; after
  ``action_timeout_s`` wall seconds it holds the last applied action, logs a warning and counts a
  timeout. Late (older stamp) and early (newer stamp) actions are ignored and counted. Tick 0 of the run
  is the exception: unanswered, it is first re-sent (``start_resends`` times, see
  :meth:`~sim_bridges.gym_sim.SimDriver.resend`), for a node that had not matched the simulator yet. The final tick of
  an episode is answered like any other; its action is discarded and the next episode is reset.
* ``free``: steps every 1 / (tick_hz * real_time_factor) wall seconds with the latest action received.

Episode k is reset with ``seed + k`` and truncated at ``max_episode_steps``; after ``episodes`` episodes (0 = until
stopped) the node prints the returns and exits. Before tick 0 it waits (at most ``start_wait_s``) until the
observation topic has ``min_subscribers`` subscriptions, each image view's ground-truth topic
``min_camera_subscribers``, ``/clock`` and the episode topic ``min_clock_subscribers`` (the belief node, the
recorder), in lockstep the action topic a publisher, and the recorder a subscription on each of ``recorder_topics``
(a recorder discovers topics in rounds, so without this it can start on the belief topic ticks after tick 0), then
``start_delay_s`` more, so that the sensors, the belief node and the policy see tick 0 (a belief node that misses
tick 0 misses the episode's START and the first tick: its beliefs, the policy's actions and the return then differ
from the in-process evaluation).

Structure: :mod:`sim_bridges.gym_sim` holds the logic (:class:`~sim_bridges.gym_sim.GymSim`: the simulator,
:class:`~sim_bridges.gym_sim.SimDriver`: when to step, which action, timeouts; no ROS); :class:`SimNode` is the
thin rclpy node. No executor timers: the node drives the driver from a ``spin_once`` loop (callbacks stay
responsive, no thread, works with the EventsExecutor whose timers misbehave in the 7.1.6 wheels, see
:mod:`f2c_ros.bags.recorder`).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node

from f2c_ros.nodes.node_main import node_parser, run_node
from f2c_ros.runtime import StopFlag
from f2c_ros.scenario import DEFAULT_SCENARIO, SCENARIO_DOC, Scenario, declare_scenario_parameters
from f2c_ros.wire.codecs import codec_for
from f2c_ros.wire.contract import ActionCodec
from f2c_ros.wire.message_types import AdapterError
from f2c_ros.wire.qos import episode_qos, qos_profile
from sim_bridges.gym_sim import GymSim, SimDriver, SimTick, TickCodecs, tick_messages

__all__ = ["SimNode", "build_parser", "main", "parameter_table"]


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
        ("min_subscribers", sum(v.kind != "image" for v in scen.views),
         "before tick 0, wait until the observation topic has this many subscriptions (the sensors of vector views)"),
        ("min_camera_subscribers", 1, "image views: before tick 0, wait until each view's ground-truth topic "
                                      "(topics.camera/VIEW) has this many subscriptions (its camera sensor; the "
                                      "recorder when recording)"),
        ("min_clock_subscribers", 1, "before tick 0, wait until /clock and the episode topic have this many "
                                     "subscriptions (the belief node; the recorder when recording)"),
        ("recorder_topics", "", "before tick 0, wait until the recorder node (recorder_node) subscribes to each "
                                "of these topics (comma-separated; f2c launch --record passes the belief, action, "
                                "sensor and skipped topics, so the bag has them from tick 0; empty = no wait)"),
        ("recorder_node", "f2c_recorder", "the node name recorder_topics' subscriptions are looked up under"),
        ("start_wait_s", 30.0, "longest wall wait for the graph before tick 0 (then start anyway, with a warning)"),
        ("start_delay_s", 0.5, "extra wall seconds once the graph is ready (discovery settles both ways)"),
        ("start_resends", 3, "lockstep: re-send tick 0 (all its messages, same stamps) up to this many times while "
                             "it goes unanswered for action_timeout_s (a node that had not yet matched the "
                             "simulator lost it), then hold the last action"),
        ("executor", "events", "rclpy executor: events (EventsExecutor) or single (SingleThreadedExecutor)"),
    ]


class SimNode(Node):
    """Thin rclpy node: parameters, publishers, the action subscription, and :meth:`run`'s spin loop.

    Args:
        node_name: ROS node name.
        context: rclpy context (default one when ``None``).
        default_scenario: The scenario when the ``scenario`` parameter is not given.
        check: Called with the loaded scenario before the simulator starts (a simulator's own checks; raise
            ``ScenarioError`` or ``ValueError`` to refuse it).
        env_parameters: ``(name, default, description)`` of extra ROS parameters handed to the simulator's
            constructor as keyword arguments of the same names (Metaworld's ``task``).
    """

    def __init__(self, node_name: str = "f2c_sim", context: Any = None, default_scenario: str | Path = DEFAULT_SCENARIO,
                 check: Callable[[Scenario], None] | None = None,
                 env_parameters: Sequence[tuple[str, Any, str]] = ()) -> None:
        super().__init__(node_name, context=context)
        env_parameters = list(env_parameters)
        scen, values = declare_scenario_parameters(self, lambda sc: parameter_table(sc) + env_parameters,
                                                   default_scenario)
        replace(scen.sim, **{k: values[k] for k in ("mode", "real_time_factor", "action_timeout_s", "seed",
                                                     "episodes", "max_episode_steps")}).check("parameters")
        if check is not None:
            check(scen)
        self.scenario = scen
        self.params = values
        image_views = [v for v in scen.views if v.kind == "image"]
        self.sim = GymSim(scen.sim.env_id, scen.tick_hz, values["seed"], values["episodes"],
                          values["max_episode_steps"], scen.action.dim, scen.action.nvec,
                          {name: values[name] for name, _, _ in env_parameters}, image_views)
        self.driver = SimDriver(self.sim, values["mode"], values["real_time_factor"], values["action_timeout_s"],
                                 values["start_resends"])
        t = scen.topics
        reliable = qos_profile("reliable")
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        clock_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # matches best-effort subscribers too
        self.codecs = TickCodecs()
        """The codecs of the clock, episode, observation and reward messages (:mod:`f2c_ros.wire.contract`)."""
        c = self.codecs
        self.pubs = {
            "clock": self.create_publisher(c.clock.message_class, t.clock, clock_qos),
            "observation": self.create_publisher(c.observation.message_class, t.observation, reliable),
            "reward": self.create_publisher(c.reward.message_class, t.reward, reliable),
            "episode": self.create_publisher(c.episode.message_class, t.episode, episode_qos()),
        }
        # image views: each view's ground-truth frames on its own topic, as its camera sensor publishes them (the
        # view's codec, header frame_id = the view), reliable like the observation
        self.image_codecs = {v.name: codec_for(replace(scen.sensor(v.name), topic=t.camera_topic(v.name)))
                             for v in image_views}
        for name, codec in self.image_codecs.items():
            self.pubs[f"camera:{name}"] = self.create_publisher(codec.message_class, t.camera_topic(name), reliable)
        self.action_names = scen.action.names
        # the action's codec: a multi-discrete action is read as sent (float64) so that 1.0000001 is refused, not
        # rounded to 1; canonical messages are read straight from their CDR bytes
        self.action_codec = ActionCodec.for_spec(scen.action)
        self.action_sub = self.create_subscription(self.action_codec.message_class, t.action, self._on_action,
                                                   reliable, raw=self.action_codec.decodes_raw)
        self.rejected_actions = 0
        """Action messages the codec refused (wrong type, length, names, NaN, stamp; bytes rclpy cannot read); the
        driver counts the rest."""

    def _on_action(self, msg: Any) -> None:
        try:
            action, stamp_ns, _ = self.action_codec.decode(msg)
        except AdapterError as err:
            self.rejected_actions += 1
            self.get_logger().warning(f"rejected action ({err.reason}): {err}")
            return
        except Exception as err:  # noqa: BLE001 - bytes rclpy cannot deserialise: counted, never a crash
            self.rejected_actions += 1
            self.get_logger().warning(f"rejected action (malformed): {type(err).__name__}: {err}")
            return
        if self.driver.on_action(action, stamp_ns) == "rejected":
            self.get_logger().warning(f"rejected action {action.tolist()} stamped {stamp_ns} ns: not an action of "
                                      f"{self.sim.env.action_space} ({self.driver.rejected})")

    def _encode_image(self, view: str, frame: np.ndarray, stamp_ns: int) -> Any:
        return self.image_codecs[view].encode(frame, stamp_ns)

    def publish_tick(self, tick: SimTick) -> None:
        """Publish one tick's messages (see the module docstring for the order)."""
        for role, msg in tick_messages(tick, self._encode_image, self.codecs):
            self.pubs[role].publish(msg)
        if tick.done:
            why = "terminated" if tick.terminated else "truncated"
            print(f"f2c-sim: episode {tick.episode} return {tick.episode_return:.3f} steps {tick.step} ({why})",
                  flush=True)

    def wait_for_graph(self, executor: Any, stop: StopFlag) -> None:
        """Wait (spinning) until subscribers/publishers are there, at most ``start_wait_s``."""
        need_subs = int(self.params["min_subscribers"])
        need_clock = int(self.params["min_clock_subscribers"])
        need_camera = int(self.params["min_camera_subscribers"])
        cameras = [self.pubs[f"camera:{name}"] for name in self.image_codecs]
        need_action = self.driver.mode == "lockstep"
        recorded = [t.strip() for t in str(self.params["recorder_topics"]).split(",") if t.strip()]
        recorder = str(self.params["recorder_node"])

        def unrecorded() -> list[str]:
            return [t for t in recorded
                    if not any(i.node_name == recorder for i in self.get_subscriptions_info_by_topic(t))]

        deadline = time.monotonic() + float(self.params["start_wait_s"])
        next_log = time.monotonic() + 5.0

        def counts() -> str:
            return (f"{self.pubs['observation'].get_subscription_count()}/{need_subs} observation subscribers, "
                    f"{self.pubs['clock'].get_subscription_count()}/{need_clock} /clock and "
                    f"{self.pubs['episode'].get_subscription_count()}/{need_clock} episode subscribers"
                    + "".join(f", {p.get_subscription_count()}/{need_camera} {p.topic_name} subscribers"
                              for p in cameras)
                    + (f", {self.action_sub.get_publisher_count()}/1 action publishers" if need_action else "")
                    + (f", {recorder} not yet on {', '.join(missing)}" if (missing := unrecorded()) else ""))

        def ready() -> bool:
            return (self.pubs["observation"].get_subscription_count() >= need_subs
                    and all(p.get_subscription_count() >= need_camera for p in cameras)
                    and self.pubs["clock"].get_subscription_count() >= need_clock
                    and self.pubs["episode"].get_subscription_count() >= need_clock
                    and (not need_action or self.action_sub.get_publisher_count() >= 1)
                    and not unrecorded())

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
        self.get_logger().info(f"{self.sim.env_id}, {d.mode} at {self.scenario.tick_hz:g} Hz sim time, seed "
                               f"{self.sim.seed}, episodes {self.sim.episodes or 'unlimited'}")
        self.publish_tick(d.start(time.monotonic()))
        while not stop and not d.finished:
            executor.spin_once(timeout_sec=min(d.wait_s(time.monotonic()), 0.1))
            now = time.monotonic()
            while not stop and d.due(now):
                if d.resend(now):
                    self.get_logger().warning(f"no action for tick 0 within {d.timeout_s} s: re-sent it "
                                              f"({d.resent}/{d.start_resends}; a node had not matched the simulator "
                                              "yet)")
                    self.publish_tick(d.current)
                    break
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
        invalid = f" (invalid {d.rejected})" if d.rejected else ""
        return (f"f2c-sim: {len(s.returns)} episodes, returns {[round(r, 3) for r in s.returns]}, mean {mean}; "
                f"ticks {s.tick + 1}, answered {d.answered}, timeouts {d.timeouts}, late {d.late_actions}, "
                f"early {d.early_actions}, rejected {self.rejected_actions + sum(d.rejected.values())}{invalid}, "
                f"tick 0 re-sent {d.resent}")


# ---------------------------------------------------------------------------------------------- command line
def build_parser(ros_argv: Sequence[str], prog: str = "f2c-sim", default_scenario: str | Path = DEFAULT_SCENARIO,
                 what: str = "the scenario's gymnasium simulator",
                 env_parameters: Sequence[tuple[str, Any, str]] = ()) -> argparse.ArgumentParser:
    """``--help`` text: what the node does and its ROS parameters with their defaults."""
    return node_parser(
        prog,
        f"Simulator node ({what}): publishes /clock, the observation (and image views' ground-truth frames), reward "
        "and episode events of the scenario contract and applies the actions it receives (lockstep or free).",
        f"{prog} --ros-args -p episodes:=2 -p mode:=free", lambda sc: parameter_table(sc) + list(env_parameters),
        ros_argv, default_scenario)


def main(argv: Sequence[str] | None = None, prog: str = "f2c-sim", default_scenario: str | Path = DEFAULT_SCENARIO,
         what: str = "the scenario's gymnasium simulator", check: Callable[[Scenario], None] | None = None,
         env_parameters: Sequence[tuple[str, Any, str]] = ()) -> int:
    """Entry point of a simulator node; returns the exit status (0 after the episodes or on SIGINT/SIGTERM, 2 on a
    configuration error). ``env_parameters``: extra ROS parameters passed to the simulator's constructor
    (:class:`SimNode`)."""
    return run_node(prog, lambda ros_argv: SimNode(default_scenario=default_scenario, check=check,
                                                   env_parameters=env_parameters),
                    lambda ros_argv: build_parser(ros_argv, prog, default_scenario, what, env_parameters), argv)


if __name__ == "__main__":
    sys.exit(main())

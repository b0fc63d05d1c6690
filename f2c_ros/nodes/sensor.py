"""``f2c-sensor``: one simulated sensor = one view's topic
(``python -m f2c_ros.nodes.sensor --ros-args -p view:=lidar``).

One executable serves every view of the scenario (``config/bipedal_ros.yaml``, ``sensors:``). The node
subscribes to the simulator's ground-truth observation, cuts out its view (``obs[view.indices]``) and
publishes it on the view's topic with the view's natural message type (:mod:`f2c_ros.wire.codecs`: a stock type,
or ``f2c_msgs/ViewState`` for a reading no standard message fits, such as the Bipedal contacts) and QoS,
stamped with the observation's stamp (the tick; a headerless Float32MultiArray view carries none). An image
view (a camera, ``config/metaworld_ros.yaml``) cannot travel in the flat observation: its sensor subscribes to
the simulator's ground-truth frames of that view instead (``sensor_msgs/Image`` on ``topics.camera/<view>``,
reliable; :meth:`f2c_ros.scenario.Topics.camera_topic`) and republishes each frame the same way, with the
same options. On the way the sensor can be imperfect:

* ``rate_hz``: publish every tick when it equals ``tick_hz``, else decimate by sim time (the first tick of
  every ``1 / rate_hz`` sim-time period is published).
* ``noise_std``: additive Gaussian noise (raw units; an image's uint8 pixel levels: the noise is added, the
  result rounded and clipped to 0..255); ``dropout``: probability that a tick's message is not
  sent. Both are seeded per tick (``noise_seed``, view index, stamp): reproducible, whatever got lost.
* ``latency_s``: the message is sent once the sim clock (``/clock``, or a newer observation) reaches
  stamp + latency; it keeps its ORIGINAL stamp.
* ``pattern`` (an :mod:`f2c_core.missing` spec such as ``random_k:2``) + ``pattern_seed``: the sensor draws
  exactly the mask :class:`sim_bridges.bipedal.env.MissingViews` draws for an episode reset with
  ``pattern_seed + k`` (:func:`f2c_core.missing.episode_mask`; the simulator resets episode k with
  ``seed + k``, so ``pattern_seed = seed`` reproduces ``make_bipedal_env(pattern=..., seed=s)`` evaluated
  with ``reset(seed=s + k)``), for T = ``max_episode_steps``, and sends nothing at ticks where its view
  is masked. The episode index k and its first tick come from the episode topic (``f2c_msgs/EpisodeEvent``
  START / END); an observation whose episode is not known yet is held until it is.

Skips are announced: for every observation it receives, the sensor sends exactly one message, the view's
reading or, when it decided to send nothing for that tick (decimated, masked by the pattern, dropped, or
dropped because its episode never became known), a SKIP on the scenario's ``skipped`` topic: a
``std_msgs/Header`` equal to the header the reading would have carried (stamp = the tick, ``frame_id`` = the
view name; :class:`f2c_ros.wire.contract.SkipCodec`), sent when the reading would have been (after its
latency). The belief node then knows at once that the view will not come for that tick instead of waiting
``wait_s`` for it (issue 11); whether a view is present stays the belief's window rule, and whether the sensor
sends stays this module's rule. ``announce_skips:=false`` turns the announcements off (silent loss).

Stopping the process (SIGINT/SIGTERM) drops the topic; the node exits cleanly and prints its counters.

Structure: :class:`SensorCore` is the plain logic (no ROS); :class:`SensorNode` is the thin rclpy node,
event driven (no timers), spun by a ``spin_once`` loop on the EventsExecutor.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from rclpy.node import Node

from f2c_core.faults import parse_fault
from f2c_core.missing import NoMissing, episode_mask, parse_pattern
from f2c_ros.nodes.node_main import node_parser, param_from_argv, run_node
from f2c_ros.scenario import (
    DEFAULT_SCENARIO,
    SCENARIO_DOC,
    Scenario,
    ScenarioError,
    SensorSpec,
    declare,
    load_scenario,
)
from f2c_ros.wire.codecs import codec_for
from f2c_ros.wire.contract import ClockCodec, EpisodeCodec, EpisodeEvent, ObservationCodec, SkipCodec
from f2c_ros.wire.message_types import AdapterError
from f2c_ros.wire.qos import episode_qos, qos_profile

__all__ = ["Reading", "SensorCore", "SensorNode", "main", "parameter_table"]


# ---------------------------------------------------------------------------------------------- plain logic
@dataclass(frozen=True)
class Reading:
    """A view message to send: the values and the ORIGINAL stamp (the tick it was measured at); ``values``
    None = a skip: nothing is sent for that tick (announced on the skipped topic)."""

    values: np.ndarray | None
    stamp_ns: int

    @property
    def skipped(self) -> bool:
        """True for a skip announcement (no reading for ``stamp_ns``)."""
        return self.values is None


class SensorCore:
    """What the sensor sends, and when; no ROS. Feed it observations (:meth:`on_observation`; an image view's
    ground-truth frames: :meth:`on_image`), episode events and clock times; each ``on_*`` call returns the
    :class:`Reading` objects to publish now, in order: every observation received (duplicates aside) becomes
    exactly one of them, its reading or a skip (``values`` None).

    Args:
        spec: The sensor spec (parameter overrides already applied).
        tick_hz: Simulator ticks per sim second.
        view_index: Position of the view among the scenario's views (mask column, noise seed).
        view_names: All view names (``V`` and ``fixed:NAME`` patterns).
        pattern: Missing-view pattern spec (``none`` = never masked).
        pattern_seed: Episode k's mask is MissingViews' mask for ``reset(seed=pattern_seed + k)``.
        horizon: T of the per-episode mask (the simulator's ``max_episode_steps``).
        noise_seed: Seeds noise and dropout (with the view index and the stamp).
        max_pending: Observations held at most while their episode is unknown (oldest dropped first).
        fault: An injected fault (:mod:`f2c_core.faults`: ``stuck``, ``bias:B``, ``noise:STD``, ``swap:I,J``)
            applied to every reading stamped at or after ``fault_start_s`` (sim seconds), before the noise.
    """

    def __init__(self, spec: SensorSpec, tick_hz: float, view_index: int, view_names: Sequence[str],
                 pattern: str = "none", pattern_seed: int = 0, horizon: int = 1600, noise_seed: int = 0,
                 max_pending: int = 256, fault: str = "none", fault_start_s: float = 0.0) -> None:
        self.image = spec.view.kind == "image"
        """An image view: fed the simulator's ground-truth frames (:meth:`on_image`), not the observation."""
        if not self.image and not spec.view.indices:
            raise ScenarioError(f"sensor {spec.name!r}: a vector view needs `indices` into the simulator observation")
        self.spec = spec
        self.tick_hz = float(tick_hz)
        self.view_index = int(view_index)
        self.view_names = list(view_names)
        self.indices = np.asarray(spec.view.indices, dtype=np.intp)
        self.pattern = parse_pattern(pattern, self.view_names)
        self.pattern.sample(1, len(self.view_names), np.random.default_rng(0))  # fail now on e.g. random_k:9
        self.masked_pattern = not isinstance(self.pattern, NoMissing)
        self.pattern_seed = int(pattern_seed)
        self.horizon = int(horizon)
        self.noise_seed = int(noise_seed)
        self.max_pending = int(max_pending)
        self.every_tick = spec.rate_hz >= self.tick_hz * (1 - 1e-9)
        self.period_ns = int(round(1e9 / spec.rate_hz))
        self.latency_ns = int(round(spec.latency_s * 1e9))
        try:
            self.fault = parse_fault(fault)
        except ValueError as err:
            raise ScenarioError(f"sensor {spec.name!r}: {err}") from None
        if not fault_start_s >= 0:
            raise ScenarioError(f"sensor {spec.name!r}: fault_start_s must be >= 0, got {fault_start_s}")
        self.fault_start_ns = int(round(fault_start_s * 1e9))
        self.counters = {k: 0 for k in ("received", "decimated", "masked", "dropped", "sent", "skips", "held",
                                        "unknown_episode", "duplicates", "time_jumps", "faulty")}
        self._starts: list[tuple[int, int]] = []  # (stamp_ns, episode index), by stamp
        self._ends: dict[int, int] = {}  # episode index -> stamp of its last tick
        self._pending: deque[tuple[np.ndarray | None, int]] = deque()  # waiting for their episode (None: decimated)
        self._delayed: deque[tuple[int, Reading]] = deque()  # (release time, reading), FIFO
        self._now_ns = -1
        self._last_stamp: int | None = None
        self._last_bucket: int | None = None
        self._mask_key: int | None = None
        self._masks = np.ones((0, len(self.view_names)), dtype=bool)

    # -------------------------------------------------------------------------------- inputs
    def on_observation(self, obs: np.ndarray, stamp_ns: int) -> list[Reading]:
        """A full simulator observation stamped ``stamp_ns`` (a vector view's sensor)."""
        if self.image:
            raise TypeError(f"sensor {self.spec.name!r} reads its image view's frames (on_image), not the observation")
        obs = np.asarray(obs, dtype=np.float32).reshape(-1)
        if obs.shape[0] <= int(self.indices.max()):
            raise AdapterError("wrong_length", f"observation has {obs.shape[0]} values; view "
                                        f"{self.spec.name!r} needs index {int(self.indices.max())}")
        return self._on_tick(stamp_ns, lambda: obs[self.indices].copy())

    def on_image(self, image: np.ndarray, stamp_ns: int) -> list[Reading]:
        """The simulator's ground-truth frame of this sensor's image view (uint8 ``[C, H, W]``) stamped ``stamp_ns``.

        Raises:
            AdapterError: ``wrong_size`` (not the view's shape), ``wrong_type`` (not uint8).
        """
        if not self.image:
            raise TypeError(f"sensor {self.spec.name!r} reads the observation (on_observation), not image frames")
        image = np.asarray(image)
        if tuple(image.shape) != tuple(self.spec.view.shape):
            raise AdapterError("wrong_size", f"frame of shape {list(image.shape)}; view {self.spec.name!r} "
                                                      f"is {list(self.spec.view.shape)}")
        if image.dtype != np.uint8:
            raise AdapterError("wrong_type", f"frame of dtype {image.dtype}; view {self.spec.name!r} is "
                                                      "uint8")
        return self._on_tick(stamp_ns, image.copy)

    def _on_tick(self, stamp_ns: int, cut: Any) -> list[Reading]:
        """The ground truth of tick ``stamp_ns`` arrived; ``cut()`` gives the view's values (called only when the
        tick is not decimated)."""
        if self._last_stamp is not None and stamp_ns <= self._last_stamp:
            if stamp_ns == self._last_stamp:
                self.counters["duplicates"] += 1
                return []
            self._time_jump(stamp_ns)
        self._last_stamp = stamp_ns
        self._now_ns = max(self._now_ns, stamp_ns)
        self.counters["received"] += 1
        values: np.ndarray | None = None
        if self._due(stamp_ns):
            values = cut()
        else:
            self.counters["decimated"] += 1
        if self.masked_pattern:  # (decimated ticks too, so that readings and skips leave in stamp order)
            self._pending.append((values, stamp_ns))
            while len(self._pending) > self.max_pending:
                self._skip(self._pending.popleft()[1])
                self.counters["unknown_episode"] += 1
            self._resolve()
            if self._pending and self._pending[-1][1] == stamp_ns:
                self.counters["held"] += 1  # its episode is not known yet
        elif values is None:
            self._skip(stamp_ns)
        else:
            self._emit(values, stamp_ns)
        return self._release()

    def on_episode(self, event: EpisodeEvent) -> list[Reading]:
        """An episode start/end event (from the episode topic)."""
        if event.kind == "start":
            if (event.stamp_ns, event.index) in self._starts:
                return self._release()  # replayed by a transient-local publisher
            if self._starts and event.stamp_ns < self._starts[-1][0]:
                self._starts.clear()  # the simulator restarted
                self._ends.clear()
            self._starts.append((event.stamp_ns, event.index))
            del self._starts[:-64]
        else:
            self._ends[event.index] = event.stamp_ns
            if len(self._ends) > 64:
                self._ends.pop(min(self._ends))
        self._resolve()
        return self._release()

    def on_clock(self, now_ns: int) -> list[Reading]:
        """The sim clock reached ``now_ns``: send what its latency held back. (A clock going backwards is
        ignored here; the next observation's stamp detects a restarted simulator.)"""
        self._now_ns = max(self._now_ns, now_ns)
        return self._release()

    # -------------------------------------------------------------------------------- internals
    def _time_jump(self, stamp_ns: int) -> None:
        """Sim time went backwards (a new simulator run): forget schedules that belong to the old run."""
        self.counters["time_jumps"] += 1
        self._last_bucket = None
        self._delayed.clear()
        self._pending.clear()
        self._now_ns = stamp_ns
        self._last_stamp = None
        self._starts = [s for s in self._starts if s[0] <= stamp_ns]
        self._ends = {k: v for k, v in self._ends.items() if v < stamp_ns}

    def _due(self, stamp_ns: int) -> bool:
        if self.every_tick:
            return True
        bucket = stamp_ns // self.period_ns
        if bucket == self._last_bucket:
            return False
        self._last_bucket = bucket
        return True

    def episode_of(self, stamp_ns: int) -> tuple[int, int] | None:
        """``(episode index, step within the episode)`` of a tick, or ``None`` while unknown."""
        start = None
        for s in reversed(self._starts):
            if s[0] <= stamp_ns:
                start = s
                break
        if start is None:
            return None
        s0, k = start
        end = self._ends.get(k)
        if end is not None and stamp_ns > end:
            return None  # after episode k ended: the next start has not arrived yet
        return k, int(round((stamp_ns - s0) * self.tick_hz / 1e9))

    def mask_row(self, episode: int, step: int) -> np.ndarray:
        """Row ``step`` of episode ``episode``'s mask ``bool[V]`` (MissingViews' draw, extended like it)."""
        if self._mask_key != episode or step >= len(self._masks):
            # same arguments -> same stream: a longer draw extends the episode's mask, keeping its rows
            self._mask_key = episode
            self._masks = episode_mask(self.pattern, self.pattern_seed, episode, self.horizon,
                                             len(self.view_names), rows=max(step + 1, self.horizon))
        return self._masks[step]

    def _resolve(self) -> None:
        while self._pending:
            values, stamp = self._pending[0]
            where = self.episode_of(stamp)
            if where is None:
                if self._starts and stamp < self._starts[0][0]:
                    self._pending.popleft()  # before every episode we know of: can never be resolved
                    self.counters["unknown_episode"] += 1
                    self._skip(stamp)
                    continue
                return
            self._pending.popleft()
            if values is None:            # decimated
                self._skip(stamp)
            elif not self.mask_row(*where)[self.view_index]:
                self.counters["masked"] += 1
                self._skip(stamp)
            else:
                self._emit(values, stamp)

    def _emit(self, values: np.ndarray, stamp_ns: int) -> None:
        spec = self.spec
        if self.fault.active and stamp_ns >= self.fault_start_ns:
            values = self.fault.apply(values, np.random.default_rng([self.noise_seed, self.view_index,
                                                                     int(stamp_ns), 1]))
            self.counters["faulty"] += 1
        if spec.dropout > 0 or spec.noise_std > 0:
            rng = np.random.default_rng([self.noise_seed, self.view_index, int(stamp_ns)])
            if spec.dropout > 0 and rng.random() < spec.dropout:
                self.counters["dropped"] += 1
                self._skip(stamp_ns)
                return
            if spec.noise_std > 0:
                noise = rng.normal(0.0, spec.noise_std, size=values.shape)
                if self.image:           # pixel levels: add, round, clip to 0..255
                    values = np.clip(np.rint(values + noise), 0, 255).astype(np.uint8)
                else:
                    values = (values + noise).astype(np.float32)
        self._delayed.append((stamp_ns + self.latency_ns, Reading(values, stamp_ns)))

    def _skip(self, stamp_ns: int) -> None:
        """Nothing is sent for tick ``stamp_ns``: queue its skip announcement (released like a reading)."""
        self._delayed.append((stamp_ns + self.latency_ns, Reading(None, stamp_ns)))

    def _release(self) -> list[Reading]:
        out = []
        while self._delayed and self._delayed[0][0] <= self._now_ns:
            r = self._delayed.popleft()[1]
            self.counters["skips" if r.values is None else "sent"] += 1
            out.append(r)
        return out

    @property
    def can_skip(self) -> bool:
        """Whether this sensor may ever send nothing for a tick (a pattern, dropout or a rate below tick_hz)."""
        return self.masked_pattern or self.spec.dropout > 0 or not self.every_tick

    def summary(self) -> str:
        """Counters as one line."""
        return f"f2c-sensor {self.spec.name}: " + ", ".join(f"{k} {v}" for k, v in self.counters.items())


# ---------------------------------------------------------------------------------------------- parameters

def parameter_table(scen: Scenario, spec: SensorSpec | None) -> list[tuple[str, Any, str]]:
    """``(name, default, description)`` of every ROS parameter (defaults from the view's sensor entry)."""
    s = spec
    return [
        ("scenario", str(scen.path), SCENARIO_DOC),
        ("view", "" if s is None else s.name, f"the view this sensor publishes (required): one of {scen.view_names}"),
        ("topic", "" if s is None else s.topic, "topic to publish on (default: the sensor entry's)"),
        ("rate_hz", scen.tick_hz if s is None else s.rate_hz, "publication rate in sim time (tick_hz = every tick)"),
        ("noise_std", 0.0 if s is None else s.noise_std, "standard deviation of additive Gaussian noise (raw units)"),
        ("dropout", 0.0 if s is None else s.dropout, "probability that a tick's message is not sent"),
        ("latency_s", 0.0 if s is None else s.latency_s, "sim-time delay before sending (the stamp is kept)"),
        ("qos", "sensor_data" if s is None else s.qos, "publisher QoS: sensor_data (best effort) or reliable"),
        ("pattern", "none", "seeded missing-view pattern (f2c_core.missing), e.g. random_k:2 or fixed:lidar"),
        ("fault", "none", "inject a fault (f2c_core.faults): stuck, stuck:VALUE, bias:B, noise:STD or swap:I,J"),
        ("fault_start_s", 0.0, "sim time (s) from which the fault applies to every reading"),
        ("pattern_seed", scen.sim.seed, "episode k's mask = MissingViews' mask for reset(seed=pattern_seed + k)"),
        ("max_episode_steps", scen.sim.max_episode_steps, "T of the per-episode mask (the simulator's step limit)"),
        ("noise_seed", scen.sim.seed, "seeds noise and dropout (with the view index and each tick's stamp)"),
        ("announce_skips", True, "for every tick this sensor sends nothing for (pattern, dropout, decimation), "
                                 "publish a std_msgs/Header (stamp = the tick, frame_id = the view) on the "
                                 "scenario's skipped topic, so the belief does not wait for it (false = silent)"),
        ("publish_cdr", True, "publish vector views as CDR bytes patched into a template (the view's codec, "
                              "f2c_ros.wire.codecs: 2-2.5 us, and rclpy converts nothing inside publish) instead of "
                              "message objects"),
        ("raw_observation", True, "read the simulator observation straight from its CDR bytes (its codec, "
                                  "f2c_ros.wire.contract.ObservationCodec: ~10 us cold against ~300 us to deserialise "
                                  "a JointState and convert it here); any other layout is deserialised as usual"),
        ("publish_log", "", "benchmarks: at exit write every sent message's (stamp ns, wall ns just before "
                            "publish) to this .npy file, int64 [N, 2] ('' = off)"),
        ("executor", "events", "rclpy executor: events (EventsExecutor) or single (SingleThreadedExecutor)"),
    ]


# ---------------------------------------------------------------------------------------------- rclpy node
class SensorNode(Node):
    """Thin rclpy node around :class:`SensorCore`.

    Subscriptions: observation (reliable keep-last 100), or for an image view the simulator's frames of that view
    (``topics.camera/<view>``, the same QoS); the episode topic (reliable, transient local, so a
    restarted sensor learns the current episode) only with a pattern; ``/clock`` (best effort) only with a
    latency. Publishers: the view's topic with the sensor's QoS; the skipped topic (reliable) when the sensor
    can skip a tick and ``announce_skips`` is on.
    """

    def __init__(self, node_name: str | None = None, context: Any = None, view: str | None = None) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        super().__init__(node_name or "f2c_sensor", context=context)
        path = declare(self, "scenario", str(DEFAULT_SCENARIO), SCENARIO_DOC)
        scen = load_scenario(path)
        name = declare(self, "view", view or "", parameter_table(scen, None)[1][2])
        if not name:
            raise ScenarioError(f"parameter `view` is required (-p view:=NAME); views: {scen.view_names}")
        base = scen.sensor(name)
        values = {n: declare(self, n, d, doc) for n, d, doc in parameter_table(scen, base)[2:]}
        spec = replace(base, topic=values["topic"] or base.topic, rate_hz=values["rate_hz"],
                       noise_std=values["noise_std"], dropout=values["dropout"], latency_s=values["latency_s"],
                       qos=values["qos"])
        spec.check("parameters")
        self.scenario, self.spec, self.params = scen, spec, values
        self.core = SensorCore(spec, scen.tick_hz, scen.view_index(name), scen.view_names, values["pattern"],
                               values["pattern_seed"], values["max_episode_steps"], values["noise_seed"],
                               fault=values["fault"], fault_start_s=values["fault_start_s"])
        self.rejected = 0
        self.publish_log: list[tuple[int, int]] | None = [] if values["publish_log"] else None
        self.codec = codec_for(spec, fast=values["publish_cdr"])
        self.pub = self.create_publisher(self.codec.message_class, spec.topic, qos_profile(spec.qos))
        t = scen.topics
        self.skip_pub = None
        self.skip_codec = SkipCodec(spec.view.name)
        if values["announce_skips"] and self.core.can_skip:
            self.skip_pub = self.create_publisher(self.skip_codec.message_class, t.skipped, qos_profile("reliable"))
        # the simulator's observation, any size: read straight from its CDR bytes after the first one of a size
        self.observation_codec = ObservationCodec(fast=bool(values["raw_observation"]))
        self.episode_codec, self.clock_codec = EpisodeCodec(), ClockCodec()
        self.source = t.camera_topic(name) if self.core.image else t.observation
        """The ground truth this sensor reads: the observation, or its image view's frames."""
        if self.core.image:
            # the simulator's frames of this view: the same message as this sensor's (the view's codec), reliable
            self._frame_codec = codec_for(replace(spec, topic=self.source))
            self.create_subscription(self._frame_codec.message_class, self.source, self._on_frame,
                                     qos_profile("reliable"))
        else:
            self.create_subscription(self.observation_codec.message_class, t.observation, self._on_observation,
                                     qos_profile("reliable"), raw=self.observation_codec.decodes_raw)
        if self.core.masked_pattern:
            self.create_subscription(self.episode_codec.message_class, t.episode, self._on_episode, episode_qos())
        if self.core.latency_ns > 0:
            self.create_subscription(self.clock_codec.message_class, t.clock, self._on_clock,
                                     QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.get_logger().info(
            f"view {name!r} from {self.source} -> {spec.topic} [{spec.type} {spec.field}] {spec.qos}, rate "
            f"{spec.rate_hz:g} Hz, noise "
            f"{spec.noise_std:g}, dropout {spec.dropout:g}, latency {spec.latency_s:g} s, pattern "
            f"{values['pattern']} (seed {values['pattern_seed']})"
            + (f", FAULT {values['fault']} from {values['fault_start_s']:g} s" if self.core.fault.active else "")
            + (", as CDR bytes" if self.codec.encodes_raw else "")
            + (f", skips announced on {t.skipped}" if self.skip_pub is not None else ""))

    def _send(self, readings: list[Reading]) -> None:
        log = self.publish_log
        encode = self.codec.encode
        for r in readings:
            if r.values is None:                  # nothing for this tick: say so (announce_skips)
                if self.skip_pub is not None:
                    self.skip_pub.publish(self.skip_codec.encode(r.stamp_ns))   # Header: frame_id = the view
                continue
            msg = encode(r.values, r.stamp_ns)      # CDR bytes (template) or the message (counted: slow_encodes)
            if log is not None:
                log.append((r.stamp_ns, time.time_ns()))
            self.pub.publish(msg)

    def _read_observation(self, msg: Any) -> tuple[np.ndarray, int]:
        """(observation, stamp) of a received observation (raw CDR bytes or a message object), by its codec.

        Raises:
            AdapterError: the codec's reason.
            Exception: bytes rclpy cannot deserialise.
        """
        obs, stamp, _ = self.observation_codec.decode(msg)
        return obs, stamp

    def _on_observation(self, msg: Any) -> None:
        try:
            obs, stamp = self._read_observation(msg)
            readings = self.core.on_observation(obs, stamp)
        except AdapterError as err:                           # rejected, never a crash
            self.rejected += 1
            self.get_logger().warning(f"rejected observation ({err.reason}): {err}")
            return
        except Exception as err:  # noqa: BLE001 - bytes rclpy cannot deserialise: malformed, never a crash
            self.rejected += 1
            self.get_logger().warning(f"rejected observation (malformed): {type(err).__name__}: {err}")
            return
        self._send(readings)

    def _on_frame(self, msg: Any) -> None:
        try:
            frame, stamp, _ = self._frame_codec.decode(msg)
            readings = self.core.on_image(frame, stamp)
        except AdapterError as err:                           # rejected (counted by reason), never a crash
            self.rejected += 1
            self.get_logger().warning(f"rejected a frame of {self.source} ({err.reason}): {err}")
            return
        self._send(readings)

    def _on_episode(self, msg: Any) -> None:
        try:
            event, _, _ = self.episode_codec.decode(msg)
        except AdapterError as err:
            self.get_logger().warning(f"ignored episode message ({err.reason}): {err}")
            return
        self._send(self.core.on_episode(event))

    def _on_clock(self, msg: Any) -> None:
        try:
            t, _, _ = self.clock_codec.decode(msg)
        except AdapterError as err:
            self.get_logger().warning(f"ignored clock message ({err.reason}): {err}")
            return
        self._send(self.core.on_clock(t))

    def summary(self) -> str:
        return self.core.summary() + f", rejected {self.rejected}"

    def close(self) -> None:
        """At exit: write the publish log (``publish_log`` parameter)."""
        if self.publish_log is not None:
            path = self.params["publish_log"]
            np.save(path, np.asarray(self.publish_log, np.int64).reshape(-1, 2))
            self.get_logger().info(f"publish log: {len(self.publish_log)} messages -> {path}")


# ---------------------------------------------------------------------------------------------- command line
def build_parser(ros_argv: Sequence[str]) -> argparse.ArgumentParser:
    """``--help`` text: what the node does and its ROS parameters with their defaults."""
    view = param_from_argv(ros_argv, "view")
    return node_parser(
        "f2c-sensor",
        "One simulated sensor: publishes one view of the simulator observation on its own topic (natural message "
        "type, QoS, rate, noise, dropout, latency and a seeded missing-view pattern from the scenario). Stop it "
        "(Ctrl-C / SIGTERM) to drop the topic.",
        "f2c-sensor --ros-args -p view:=lidar -p pattern:=random_k:2 -p pattern_seed:=0",
        lambda scen: parameter_table(scen, scen.sensor(view) if view else None), ros_argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``f2c-sensor``; returns the exit status (0 on SIGINT/SIGTERM, 2 on a configuration error)."""
    def make(ros_argv: list[str]) -> SensorNode:
        view = re.sub(r"\W", "_", param_from_argv(ros_argv, "view") or "unset")
        return SensorNode(node_name=f"f2c_sensor_{view}")

    return run_node("f2c-sensor", make, build_parser, argv)


if __name__ == "__main__":
    sys.exit(main())

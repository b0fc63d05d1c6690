"""``f2c-belief``: the belief-state node: fuses whichever views arrived in time into the MV-SSM belief.

    python -m f2c_ros.nodes.belief_node --ros-args -p scenario:=config/bipedal_ros.yaml -p model:=models/bipedal_f2c.pt

Per the scenario contract (``config/bipedal_ros.yaml``) it subscribes to every sensor topic (QoS: the
sensor's ``qos``, ``sensor_data`` = best effort by default), ``/clock``, the episode topic
(``f2c_msgs/EpisodeEvent``: a START resets the belief at its tick) and the action topic (sensor_msgs/JointState,
``name`` = the scenario's ``action.names``, ``effort`` = the action: a_{t-1} for the next tick, fed to the model
encoded by the scenario's :class:`f2c_core.actions.ActionEncoding`: a continuous action clipped to
``[-action_clip, action_clip]``, a multi-discrete one (SUMO: the 4 junctions' phases) as its concatenated one-hots,
after checking that its values are integer category indices; a node hosting the policy, ``-p policy:=``,
publishes there instead and keeps its own actions without reading them back), and publishes

* the belief (``f2c_msgs/Belief``: header.stamp = the tick, header.frame_id = the scenario name, ``tick`` = this
  node's tick counter (0, 1, ...), ``episode`` = the index of the episode the tick belongs to (of the latest
  START stamped at or before it; 0 before any), ``mean`` float32, ``variance`` float64 (exp of the filter's
  log-variance, exactly), ``views`` = the scenario's views and ``fused`` = which of them were present in the
  window and fused) once per tick, every tick, whatever is missing; serialised by patching a
  the belief codec's template (:class:`f2c_ros.wire.contract.BeliefCodec`: no message object per tick);
* ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``, one status per view: OK / WARN (missing at the
  last tick, missing ticks or rejections since the last report) / STALE (silent for ``stale_after_s``),
  with rate, age, missing and rejected counts by reason, and the fusion step latency) at ``diagnostics_hz``;
* the ``~/reset`` service (``std_srvs/Trigger``): restart the belief (N(0, I) prior, a_{t-1} = 0).

Ticks (``tick_source``): ``clock`` fuses tick t when a new sim time t appears on ``/clock``; lockstep
friendly, it fuses as soon as every view whose sensor is alive delivered its message for t or announced
on the skipped topic (std_msgs/Header, stamp t, frame_id the view) that it sends none (and the policy's
answer to the previous tick arrived), or after ``wait_s`` wall seconds (``first_wait_s`` for the run's first
tick, which a lockstep simulator re-sends to nodes that lost it), so a dead sensor costs ``wait_s``
once and is masked from then on, and a sensor skipping ticks by design costs nothing (see
:mod:`f2c_ros.belief_core`). ``timer`` fuses at ``tick_hz`` wall rate at the latest sim time (the system
time when there is no ``/clock``), for free-running graphs.

All logic (window, validation, fusion, health) is :class:`f2c_ros.belief_core.BeliefCore`; this module
wires it to rclpy. The spin loop calls ``spin_once`` and checks its deadlines itself (no executor timers:
the EventsExecutor's timers misbehave in the 7.1.6 wheels, see :mod:`f2c_ros.bags.recorder`).
"""
from __future__ import annotations

import argparse
import sys
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.node import Node

from f2c_ros.belief_core import BeliefCore, ViewStatus, make_belief_filter
from f2c_ros.nodes.node_main import node_parser, run_node
from f2c_ros.nodes.rate_limited_log import RateLimitedLog
from f2c_ros.presence import is_resent_start
from f2c_ros.runtime import StopFlag
from f2c_ros.scenario import SCENARIO_DOC, Scenario, declare_scenario_parameters
from f2c_ros.wire.codec import ViewCodec
from f2c_ros.wire.codecs import codec_for
from f2c_ros.wire.contract import ActionCodec, BeliefCodec, ClockCodec, EpisodeCodec, SkipCodec
from f2c_ros.wire.fields import header, ns_to_stamp
from f2c_ros.wire.message_types import VIEW_STATE, AdapterError
from f2c_ros.wire.qos import qos_profile
from f2c_ros.wire.ros_env import get_message_class

__all__ = ["BeliefNode", "main", "parameter_table"]

TICK_SOURCES = ("clock", "timer")
_LEVELS = {"OK": b"\x00", "WARN": b"\x01", "ERROR": b"\x02", "STALE": b"\x03"}


def parameter_table(scen: Scenario) -> list[tuple[str, Any, str]]:
    """``(name, default, description)`` of every ROS parameter of the belief node; defaults from ``scen``."""
    b = scen.belief
    return [
        ("scenario", str(scen.path), SCENARIO_DOC),
        ("model", str(scen.model or ""), "MV-SSM checkpoint (f2c/slac/mvtcae) whose views must be the scenario's"),
        ("window_s", b.window_s, "a view is present at tick t iff its newest message's stamp is in (t - window_s, t] "
                                 "(sim seconds)"),
        ("wait_s", b.wait_s, "clock ticks: wall seconds to wait for the alive views' messages of a tick before "
                             "fusing without them"),
        ("first_wait_s", 1.0, "clock ticks: wait_s of the run's first tick (none fused yet, or after the sim time "
                              "went back): a sensor that had not matched the simulator yet lost that tick, and a "
                              "lockstep simulator re-sends it after its action_timeout_s (start_resends)"),
        ("max_future_s", b.max_future_s, "stamps more than this ahead of the sim clock are rejected (future)"),
        ("diagnostics_hz", b.diagnostics_hz, "/diagnostics publications per wall second"),
        ("tick_source", "clock", "clock: fuse at each new sim time on /clock (lockstep friendly); timer: fuse at "
                                 "tick_hz wall rate (free running)"),
        ("tick_hz", scen.tick_hz, "timer ticks per wall second (tick_source timer)"),
        ("action_clip", 1.0, "continuous actions: clip received actions to [-action_clip, action_clip] as the "
                             "simulator applies them (0 = no clipping; a multi-discrete action is one-hot encoded)"),
        ("policy", "", "host this latent policy (SB3 zip) in-process: publish the action right after each belief, "
                       "one DDS hop less than a separate policy node ('' = no action from this node)"),
        ("warm_policy", True, "with a hosted policy: when a new /clock tick appears, run the policy once on the last "
                              "belief (result unused), so that its code and weights are in the CPU caches when the "
                              "tick's last view arrives (act p50 58 -> 40 us here, bench/README.md)"),
        ("stale_after_s", 1.0, "a view silent for this many wall seconds reports STALE"),
        ("raw_views", True, "subscribe to vector views as raw CDR and read canonical messages straight from the "
                            "bytes (the view's codec, f2c_ros.wire.codecs; any other message is deserialised as "
                            "usual)"),
        ("log_every_s", 5.0, "at most one log line per view and rejection reason per this many wall seconds"),
        ("executor", "events", "rclpy executor: events (EventsExecutor) or single (SingleThreadedExecutor)"),
        ("history_s", b.history_s, "re-filtering: keep this many sim seconds of ticks; a message arriving after its "
                                   "tick was fused is fused into it and the ticks since are filtered again (0 = "
                                   "rejected as late)"),
        ("gating", bool(b.gate_thresholds or b.frozen_after_s),
         "consistency gating: mask a present view further from the tick's prior than its belief.gate_thresholds entry "
         "(or frozen for its belief.frozen_after_s; views without either are never gated; false = off)"),
        ("gate_space", b.gate_space, "what gating compares: latent (the view's posterior against the prior) or "
                                     "observation (its reading against the decoded prior mean)"),
        ("view_information", b.view_information, f"publish each view's information (KL from the belief to the belief "
                                                 f"fused without it, nats) on {scen.topics.information} every tick"),
        ("virtual_views", ",".join(b.virtual_views), f"comma-separated views whose decoded reconstruction is published "
                                                     f"on {scen.topics.virtual}/<view> at ticks they are not fused"),
    ]


class BeliefNode(Node):
    """Thin rclpy node around :class:`~f2c_ros.belief_core.BeliefCore` (see the module docstring).

    Args:
        node_name: ROS node name (the reset service is ``/<node_name>/reset``).
        context: rclpy context (the default one when ``None``).

    Raises:
        ScenarioError, FileNotFoundError, ValueError: Bad scenario, missing checkpoint, views that do not
            match the model, or bad parameter values (the message names the problem).
    """

    def __init__(self, node_name: str = "f2c_belief", context: Any = None) -> None:
        super().__init__(node_name, context=context)
        scen, p = declare_scenario_parameters(self, parameter_table)
        self.scenario, self.params = scen, p
        if p["tick_source"] not in TICK_SOURCES:
            raise ValueError(f"parameter tick_source must be one of {TICK_SOURCES}, got {p['tick_source']!r}")
        for name in ("window_s", "diagnostics_hz", "tick_hz", "log_every_s"):
            if not p[name] > 0:
                raise ValueError(f"parameter {name} must be > 0, got {p[name]}")
        for name in ("wait_s", "first_wait_s", "max_future_s", "action_clip", "stale_after_s", "history_s"):
            if not p[name] >= 0:
                raise ValueError(f"parameter {name} must be >= 0, got {p[name]}")

        self.model, self.checkpoint = _load_mvssm(p["model"], scen)
        tick_ns = 1e9 / scen.tick_hz
        # sensors slower than the tick rate are used when inside the window but never waited for
        # nor sensors with a latency: their message of a tick comes after it (re-filtered with history_s)
        waited = [n for n, s in scen.sensors.items() if 1e9 / s.rate_hz <= tick_ns * 1.001 and s.latency_s == 0]
        virtual = [v.strip() for v in str(p["virtual_views"]).split(",") if v.strip()]
        unknown = [v for v in virtual if v not in scen.view_names]
        if unknown:
            raise ValueError(f"parameter virtual_views names unknown view(s) {unknown}; views: {scen.view_names}")
        from f2c_ros.virtual_views import VirtualViews

        gates = scen.belief.gate_thresholds if p["gating"] else {}
        predictor = VirtualViews(self.model, list(gates)).predict if p["gate_space"] == "observation" else None
        self.core = BeliefCore(scen.views, make_belief_filter(self.model), p["window_s"], p["max_future_s"],
                               action_dim=self.model.action_dim,
                               action_encoding=scen.action.encoding(p["action_clip"] or None),
                               waited_views=waited, stale_after_s=p["stale_after_s"],
                               gate_thresholds=gates, gate_space=p["gate_space"], predictor=predictor,
                               frozen_after_s=scen.belief.frozen_after_s if p["gating"] else None,
                               history_s=p["history_s"],
                               fault_after_s=scen.belief.fault_after_s,
                               view_information=bool(p["view_information"]))
        self.action_names = scen.action.names
        D = self.model.cfg.latent_dim
        self.wait_s = float(p["wait_s"])
        self.first_wait_s = max(float(p["first_wait_s"]), self.wait_s)
        self.limit = RateLimitedLog(p["log_every_s"])

        # time state
        self.sim_now_ns: int | None = None      # latest /clock value
        self.pending_ns: int | None = None      # clock tick waiting for its views
        self.pending_since = 0.0                # monotonic time the pending tick appeared
        self.pending_wait = 0.0                 # its wait: first_wait_s for the run's first tick, else wait_s
        self.deadline = 0.0
        self.timeouts = 0                       # ticks fused after wait_s with something still missing
        self.preempted = 0                      # ticks fused because the next /clock tick arrived first
        self.late_starts = 0                    # episode starts that arrived after their tick was fused
        self.episode = 0                        # index of the episode the ticks belong to (the Belief's episode)
        self._starts: deque[tuple[int, int]] = deque()   # (stamp, index) of episode starts not reached yet
        self._last_start: tuple[int, int] | None = None  # the latest start taken (a re-sent copy is ignored)
        self.e2e_us: deque[float] = deque(maxlen=1000)   # clock receipt -> belief published, wall us
        self.act_us: deque[tuple[float, float]] = deque(maxlen=1000)  # hosted policy: (act, action publish) us
        period = 1.0 / p["tick_hz"]
        self.timer_period = period
        self.next_timer = time.monotonic() + period
        self.diag_period = 1.0 / p["diagnostics_hz"]
        self.next_diag = time.monotonic() + self.diag_period

        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Header
        from std_srvs.srv import Trigger

        # the belief as CDR bytes patched per tick (stamp, tick, episode, mean, variance, fused); frame id and view
        # names fixed: the scenario's
        self.belief_codec = BeliefCodec(D, scen.view_names, scen.name)
        self.clock_codec, self.episode_codec, self.skip_codec = ClockCodec(), EpisodeCodec(), SkipCodec()
        # a multi-discrete action is read as sent (float64): 1.0000001 is refused (not_integer), not rounded to 1
        self.action_codec = ActionCodec.for_spec(scen.action)
        t = scen.topics
        reliable = qos_profile("reliable")
        # everything slow (the hosted policy's load) and the publishers before any subscription: the simulator
        # starts ticking once this node subscribes to /clock, and a node still loading would miss those ticks
        self.policy = None
        self._warm = None                       # (mean, var) the policy is warmed up on (parameter warm_policy)
        self._warm_policy = bool(p["warm_policy"])
        if p["policy"]:
            from f2c_ros.latent_policy import LatentPolicy

            self.policy = LatentPolicy.load(p["policy"])
            self.policy.resolve_variance(D)
            self.policy.check_action(scen.action.names, scen.action.nvec, p["policy"])
            self.action_pub = self.create_publisher(JointState, t.action, reliable)
            self._action_out = ActionCodec(scen.action.names)
            self.get_logger().info(f"hosting the latent policy {p['policy']} (actions on {t.action})")
        self.belief_pub = self.create_publisher(self.belief_codec.message_class, t.belief, reliable)
        self.subs = []
        # one codec per view: raw CDR read straight from the bytes when its type has a fast path (its
        # slow_decodes count the raw messages that missed it), message objects otherwise
        self.codecs = {name: codec_for(spec, fast=p["raw_views"]) for name, spec in scen.sensors.items()}
        for name, spec in scen.sensors.items():
            codec = self.codecs[name]
            self.subs.append(self.create_subscription(codec.message_class, spec.topic, self._view_callback(name, codec),
                                                      qos_profile(spec.qos), raw=codec.decodes_raw))
        # /clock best effort: matches reliable and best-effort clock publishers alike
        self.subs.append(self.create_subscription(Clock, t.clock, self._on_clock,
                                                  QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)))
        self.subs.append(self.create_subscription(self.episode_codec.message_class, t.episode,
                                                  self._on_episode, reliable))
        self.subs.append(self.create_subscription(Header, t.skipped, self._on_skipped, reliable))
        if not p["policy"]:
            # a hosted policy's actions go to the core directly, never on a DDS round trip back to this node
            self.subs.append(self.create_subscription(JointState, t.action, self._on_action, reliable,
                                                      raw=self.action_codec.decodes_raw))
        self.info_pub = None
        if self.core.view_information:
            self._view_state = get_message_class(VIEW_STATE)
            self.info_pub = self.create_publisher(self._view_state, t.information, reliable)
        self.virtual = VirtualViews(self.model, virtual)
        self.virtual_pubs = {}
        for name in virtual:
            spec = scen.sensors[name]
            codec = codec_for(spec, fast=True)
            self.virtual_pubs[name] = (codec, self.create_publisher(codec.message_class, t.virtual_topic(name),
                                                                    qos_profile(spec.qos)))
        self.diag_pub = self.create_publisher(DiagnosticArray, t.diagnostics, 10)
        self.reset_srv = self.create_service(Trigger, "~/reset", self._on_reset)
        self.get_logger().info(
            f"belief over {len(scen.views)} views {scen.view_names} (D={D}, {type(self.core.filter).__name__}) "
            f"from {p['model']}; window {p['window_s']} s, ticks from {p['tick_source']}"
            + (f", wait {self.wait_s} s" if p["tick_source"] == "clock" else f" at {p['tick_hz']} Hz"))

    # ------------------------------------------------------------------ callbacks
    def _view_callback(self, name: str, codec: ViewCodec) -> Any:
        """The subscription callback of one view: a message object or raw CDR bytes, read by the view's codec
        (``checked``: its raw decoder read a canonical message)."""
        core, decode = self.core, codec.decode

        def callback(msg: Any) -> None:
            receive = time.monotonic_ns()
            detail = ""
            checked = False
            try:
                values, stamp, checked = decode(msg)
            except AdapterError as err:
                values, stamp, detail = err.reason, None, str(err)
            except Exception as err:  # a message the adapter did not expect: count it, never crash
                values, stamp, detail = "malformed", None, f"{type(err).__name__}: {err}"
            reason = core.on_view(name, values, stamp, receive, self._now_sim(), checked)
            if reason is not None:
                if (more := self.limit((name, reason))) is not None:
                    self.get_logger().warning(
                        f"rejected a {name!r} message ({reason})"
                        + (f": {detail}" if detail else f", stamp {stamp}, sim time {self.sim_now_ns}") + more)
            elif self.pending_ns is not None and core.ready(self.pending_ns):
                self.fuse(self.pending_ns)

        return callback

    def _now_sim(self) -> int | None:
        """The current sim time; without any /clock in timer mode, the system time."""
        if self.sim_now_ns is None and self.params["tick_source"] == "timer":
            return time.time_ns()
        return self.sim_now_ns

    def _on_clock(self, msg: Any) -> None:
        try:
            t = self.clock_codec.decode(msg)[0]
        except AdapterError as err:
            if (more := self.limit(("clock", err.reason))) is not None:
                self.get_logger().warning(f"ignored a /clock message: {err}{more}")
            return
        if self.sim_now_ns is not None and t < self.sim_now_ns:
            self.get_logger().warning(f"sim time went back ({self.sim_now_ns} -> {t} ns): forgetting buffered "
                                      "messages")
            self.core.time_jump()
            self.pending_ns = None
            self._starts.clear()
        self.sim_now_ns = t
        if self.params["tick_source"] != "clock":
            return
        last = self.core.last_tick_ns
        if (last is not None and t <= last) or (self.pending_ns is not None and t <= self.pending_ns):
            return
        if self.pending_ns is not None:
            self.preempted += 1
            self.fuse(self.pending_ns)
        now = time.monotonic()
        self.pending_wait = self.first_wait_s if last is None else self.wait_s
        self.pending_ns, self.pending_since, self.deadline = t, now, now + self.pending_wait
        if self.core.ready(t):
            self.fuse(t)
        elif self._warm is not None:
            self.policy.act(*self._warm)           # warm-up only (parameter warm_policy)

    def _on_episode(self, msg: Any) -> None:
        try:
            ev = self.episode_codec.decode(msg)[0]
        except AdapterError as err:
            if (more := self.limit(("episode", err.reason))) is not None:
                self.get_logger().warning(f"ignored an episode message: {err}{more}")
            return
        if ev.kind != "start":
            return
        if is_resent_start((ev.stamp_ns, ev.index), self._last_start, self.sim_now_ns):
            return        # a copy: the simulator re-sends tick 0 with its start (SimDriver.resend); not a restart
        self._last_start = (ev.stamp_ns, ev.index)
        if self._starts and ev.stamp_ns < self._starts[-1][0]:
            self._starts.clear()                 # another time line (a restarted simulator)
        self._starts.append((ev.stamp_ns, ev.index))
        if self.core.last_tick_ns is not None and self.core.last_tick_ns >= ev.stamp_ns:
            if not self.core.start_after_fused(ev.stamp_ns):   # adopted when only its first tick was fused
                self.late_starts += 1
                if (more := self.limit("late_start")) is not None:
                    self.get_logger().warning(f"episode {ev.index} start (tick {ev.stamp_ns} ns) arrived after "
                                              f"that tick was fused: belief reset from the next tick{more}")
        else:
            self.core.reset(start_ns=ev.stamp_ns)
        if self.pending_ns is not None and self.core.ready(self.pending_ns):
            self.fuse(self.pending_ns)

    def _on_skipped(self, msg: Any) -> None:
        try:
            view, stamp, _ = self.skip_codec.decode(msg)
        except AdapterError as err:
            if (more := self.limit(("skipped", err.reason))) is not None:
                self.get_logger().warning(f"ignored a skip announcement: {err}{more}")
            return
        reason = self.core.on_skip(view, stamp, self._now_sim())
        if reason is not None:
            if (more := self.limit(("skipped", view, reason))) is not None:
                self.get_logger().warning(f"ignored a skip announcement of {view!r} stamped {stamp} ns ({reason}), "
                                          f"sim time {self.sim_now_ns}{more}")
        elif self.pending_ns is not None and self.core.ready(self.pending_ns):
            self.fuse(self.pending_ns)

    def _on_action(self, msg: Any) -> None:
        try:
            action, stamp, _ = self.action_codec.decode(msg)
        except AdapterError as err:
            reason = self.core.on_action(err.reason, None)
            if (more := self.limit(("action", reason))) is not None:
                self.get_logger().warning(f"rejected an action ({reason}): {err}{more}")
            return
        reason = self.core.on_action(action, stamp)
        if reason is not None and reason != "previous_episode" and (more := self.limit(("action", reason))) is not None:
            self.get_logger().warning(f"rejected an action stamped {stamp} ns ({reason}){more}")
        if self.pending_ns is not None and self.core.ready(self.pending_ns):
            self.fuse(self.pending_ns)

    def _on_reset(self, request: Any, response: Any) -> Any:
        self.core.reset()
        response.success = True
        response.message = f"belief reset after tick {self.core.last_tick_ns} (reset #{self.core.episodes})"
        self.get_logger().info(response.message)
        return response

    # ------------------------------------------------------------------ fusion and periodic work
    def fuse(self, t_ns: int) -> None:
        """Fuse tick ``t_ns`` and publish the belief stamped ``t_ns`` (and, hosting a policy, the action)."""
        mean, var, fused = self.core.fuse_tick(t_ns)  # its bookkeeping (settle) waits until the action is out
        if self.policy is not None:
            # act first: the action is on the critical path of the loop, the belief message is not
            start = time.perf_counter_ns()
            action = self.policy.act(mean, var)
            acted = time.perf_counter_ns()
            self.action_pub.publish(self._action_out.encode(action, t_ns))   # template bytes: no conversion
            self.act_us.append(((acted - start) / 1e3, (time.perf_counter_ns() - acted) / 1e3))
            self.core.on_action(action, t_ns)    # a_t of the next tick, encoded (also prepares its prior)
            if self._warm_policy:
                self._warm = (mean, var)
        self.core.settle()
        starts = self._starts
        while starts and starts[0][0] <= t_ns:       # the episode of this tick: the latest start at or before it
            self.episode = starts.popleft()[1]
        tick = self.core.ticks - 1
        # float64 variance: log(variance) gives back the float32 logvar exactly
        self.belief_pub.publish(self.belief_codec.encode(mean, var, t_ns, tick=tick, episode=self.episode,
                                                         fused=fused))   # template bytes: no conversion
        if self.pending_ns == t_ns:
            self.e2e_us.append((time.monotonic() - self.pending_since) * 1e6)
            self.pending_ns = None
        # off the critical path: the action and the belief are out
        if self.info_pub is not None:
            self.info_pub.publish(self._view_state(header=header(t_ns, self.scenario.name),
                                                   names=self.scenario.view_names,
                                                   data=self.core.information.astype(np.float32)))
        if self.virtual:
            missing = self.virtual.missing(fused)
            if missing:
                for name, values in self.virtual.reconstruct(mean, missing).items():
                    codec, pub = self.virtual_pubs[name]
                    pub.publish(codec.encode(values, t_ns))

    def poll(self) -> float:
        """Deadlines: a pending tick's ``wait_s``, timer ticks, diagnostics. Returns seconds to the next one."""
        now = time.monotonic()
        if self.pending_ns is not None and now >= self.deadline:
            t = self.pending_ns
            self.timeouts += 1
            missing = self.core.waiting_for(t)
            if (more := self.limit(("timeout", tuple(missing)))) is not None:
                self.get_logger().info(f"tick {t / 1e9:.3f} s: fused after waiting {self.pending_wait} s without "
                                       f"{missing}{more}")
            self.fuse(t)
        if self.params["tick_source"] == "timer" and now >= self.next_timer:
            self.next_timer = max(self.next_timer + self.timer_period, now)
            t = self._now_sim()
            if t is not None and (self.core.last_tick_ns is None or t > self.core.last_tick_ns):
                self.fuse(t)
        if now >= self.next_diag:
            self.next_diag = max(self.next_diag + self.diag_period, now)
            self.publish_diagnostics()
        nxt = self.next_diag
        if self.params["tick_source"] == "timer":
            nxt = min(nxt, self.next_timer)
        if self.pending_ns is not None:
            nxt = min(nxt, self.deadline)
        return max(0.0, nxt - time.monotonic())

    def publish_diagnostics(self) -> None:
        """One ``DiagnosticStatus`` per view on the diagnostics topic."""
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        arr = DiagnosticArray()
        stamp = self.sim_now_ns if self.sim_now_ns is not None else time.time_ns()
        arr.header.stamp = ns_to_stamp(stamp)
        statuses: list[ViewStatus] = self.core.diagnostics(time.monotonic_ns())
        for st in statuses:
            values = dict(st.values)
            values["wait_timeouts"] = str(self.timeouts)
            arr.status.append(DiagnosticStatus(
                level=_LEVELS[st.level], name=f"{self.get_name()}: {st.name}", message=st.message,
                hardware_id=self.scenario.sensors[st.name].topic,
                values=[KeyValue(key=k, value=v) for k, v in values.items()]))
        self.diag_pub.publish(arr)

    def run(self, executor: Any, stop: StopFlag) -> None:
        """Spin until ``stop`` is set (or rclpy shuts down)."""
        import rclpy

        context = self.context
        while not stop and rclpy.ok(context=context):
            executor.spin_once(timeout_sec=min(self.poll(), 0.05))
        self.poll()

    def summary(self) -> str:
        """Counters for the log at exit."""
        c = self.core
        p50, pmax = c.latency_us()
        e2e = np.fromiter(self.e2e_us, float) if self.e2e_us else None
        lines = [f"f2c-belief: {c.ticks} ticks, {c.episodes} resets, {self.timeouts} wait timeouts, "
                 f"{self.preempted} preempted, {self.late_starts} late episode starts; step latency p50 "
                 f"{_us(p50)} max {_us(pmax)}"
                 + ("" if e2e is None else f"; clock -> belief p50 {_us(float(np.median(e2e)))} "
                                           f"max {_us(float(e2e.max()))}")]
        if self.act_us:
            act, pub = np.median(np.array(self.act_us), axis=0)
            lines.append(f"  hosted policy: act p50 {_us(float(act))}, action publish p50 {_us(float(pub))}")
        for name, h in c.health.items():
            rej = ", ".join(f"{k} {v}" for k, v in sorted(h.rejected.items())) or "none"
            codec = self.codecs[name]
            raw = (f", deserialised (not the raw fast path) {codec.slow_decodes}" if codec.decodes_raw else "")
            lines.append(f"  {name}: received {h.received}, accepted {h.accepted}, missing ticks {h.missing_ticks}, "
                         f"announced skips {h.skips} (ignored {h.skips_ignored}), rejected: {rej}{raw}")
        if c.gating:
            lines.append("  gating: " + ", ".join(f"{n} inconsistent {h.inconsistent_ticks}"
                                                  + (" (faulty)" if h.faulty else "")
                                                  for n, h in c.health.items() if c.gated_view(n)))
        if c.history_ns:
            lines.append(f"  re-filtering: {c.refilters} re-filters, {c.refiltered_steps} steps re-run; late messages "
                         + ", ".join(f"{n} {h.late}" for n, h in c.health.items()))
        if self.virtual:
            lines.append("  virtual views published: "
                         + ", ".join(f"{n} {k}" for n, k in self.virtual.published.items()))
        if c.action_rejected:
            lines.append(f"  actions: received {c.action_received}, rejected {c.action_rejected}")
        return "\n".join(lines)


def _us(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.0f} us"


def _load_mvssm(path: str, scen: Scenario) -> tuple[Any, dict[str, Any]]:
    """Load the checkpoint, checking its views against the scenario's; only MV-SSM methods have a belief."""
    from f2c_core.checkpoint import load_model
    from f2c_core.mvssm import MVSSM

    if not path:
        raise FileNotFoundError(f"no model: set the parameter model:=<checkpoint> (the scenario {scen.path} names "
                                "none)")
    if not Path(path).exists():
        raise FileNotFoundError(f"model checkpoint not found: {path} (train one, or pass -p model:=<checkpoint>)")
    model, ckpt = load_model(path, expected_views=scen.views, what=f"scenario {scen.path.name}")
    if not isinstance(model, MVSSM):
        raise ValueError(f"{path}: method {ckpt.get('method')!r} has no belief state; the belief node needs an "
                         "MV-SSM checkpoint (f2c, slac or mvtcae)")
    if model.action_dim != scen.sim.action_dim:
        raise ValueError(f"{path}: model action_dim {model.action_dim} != the scenario's {scen.sim.action_dim}")
    import torch

    torch.set_num_threads(1)  # batch-1 steps: threads only add overhead (and the graph shares the cores)
    return model, ckpt


# ---------------------------------------------------------------------------------------------- command line
def build_parser(ros_argv: Sequence[str]) -> argparse.ArgumentParser:
    """``--help``: what the node does and its ROS parameters with their defaults."""
    return node_parser(
        "f2c-belief",
        "F2C belief node: fuses the sensor views that arrived within the window into the MV-SSM belief (Eq. 11), "
        "publishes it every tick with /diagnostics per view; ~/reset restarts it.",
        "f2c-belief --ros-args -p model:=models/bipedal_f2c.pt -p wait_s:=0.02", parameter_table, ros_argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``f2c-belief``; returns the exit status (2 on a configuration error)."""
    return run_node("f2c-belief", lambda ros_argv: BeliefNode(), build_parser, argv)


if __name__ == "__main__":
    sys.exit(main())

"""End-to-end latency of the F2C ROS 2 pipeline at 50 Hz vs a bare two-hop relay chain, and the belief node's CPU.

Run inside the private network namespace (every process here starts rclpy)::

    bash scripts/netns.sh python bench/bench_ros_latency.py                       # defaults: ~1.5-2 min
    bash scripts/netns.sh python bench/bench_ros_latency.py --executor single --ticks 3000

In ONE run, with the same executor (``--executor``) for every node that spins:

(a) The product pipeline. This process is the harness and plays the simulator: free-running at ``--rate`` Hz
    wall time, it publishes per tick ``/clock``, the episode start/end events (``f2c_msgs/EpisodeEvent``) and the
    full observation (``sensor_msgs/JointState``) from a real BipedalWalker-v3 rollout with seeded random actions
    (or random plausible observations, ``--obs random``). Separate processes: the 5 real sensor nodes
    (``python -m f2c_ros.nodes.sensor``, one per view), the belief node (``f2c_ros.nodes.belief_node``, a random MV-SSM
    checkpoint with the default Bipedal architecture, latent 24) and the policy node (``f2c_ros.nodes.policy_node``, an
    untrained SB3 PPO on Box(24)). Latency of tick t = time the harness receives the action for t minus the
    publish time of the LAST of the 5 sensor messages of t. Publish times (``--observe``):
    ``log`` (default): each sensor runs with ``-p publish_log:=`` and writes (stamp, wall ns just before
    ``publish``) per message, read after the run; every sensor topic then has exactly one reader (the belief
    node), as in production, and the harness spends no CPU on the sensor messages while the belief works.
    ``subscribe``: the harness also subscribes to the 5 sensor topics and takes the DDS source timestamps that
    rclpy hands a callback as MessageInfo (``info['source_timestamp']``, the same clock as ``time.time_ns``;
    the harness receive time is the check); a headerless view (a scenario with a Float32MultiArray sensor; the
    Bipedal contacts are an ``f2c_msgs/ViewState`` with a header now) is matched to its tick by the publisher's
    sequence number. Ticks whose 5 sensor messages or action did not all arrive are left out and counted.
(b) A bare two-hop chain: ``chain-pub`` (JointState at ``--rate`` Hz on its own clock, separate process) ->
    ``relay`` (separate process, republishes on receipt) -> this process. Latency = final receive time minus
    the original publish time: the header stamp, the wall time just before ``publish`` (``log``), or the first
    hop's source timestamp from a second harness subscription (``subscribe``; the header stamp is the check).
(c) CPU of the belief node while the pipeline runs at 50 Hz with 5 views: utime + stime from
    ``/proc/<pid>/stat`` over the measured pipeline blocks, as % of one core; the sensors', the policy's,
    the relay's and the harness's CPU for context.

The two are measured in alternating blocks (``--block`` ticks each; the first ``--warmup`` of each are discarded)
while all processes stay up, so both see the same background load. Prints tables with p50/p90/p99/max and the
targets (p50(pipeline) / p50(bare 2-hop) <= 1.25, p99(pipeline) <= 5 ms, belief CPU <= 10 % of one core), and
writes ``bench/out/ros_latency.json`` and ``bench/out/ros_latency.png`` (histogram + CDF); child logs go to
``bench/out/logs_ros_latency/``.

Note: the pipeline has three DDS hops after the sensors (sensor -> belief -> policy -> harness) plus the fusion
and the policy forward pass (two with ``--fused-policy``: the policy inside the belief node); the bare chain has
two hops and no work.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ros_bench_common import (  # noqa: E402
    NS,
    OUT_DIR,
    ROOT,
    Children,
    create_info_subscription,
    fmt,
    header_stamp_ns,
    init_rclpy,
    install_stop_signals,
    machine_info,
    make_executor,
    print_table,
    reliable_qos,
    require_private_netns,
    run_main,
    save_json,
    spin_for,
    stats_ms,
)

PROG = "bench/bench_ros_latency.py"
TARGET_RATIO = 1.25
TARGET_P99_MS = 5.0
TARGET_BELIEF_CPU = 10.0
CHAIN_A, CHAIN_B = "/bench/chain/a", "/bench/chain/b"


# ---------------------------------------------------------------------------------------------- set-up
def build_parser() -> argparse.ArgumentParser:
    """Command line."""
    p = argparse.ArgumentParser(
        prog=PROG, formatter_class=argparse.RawDescriptionHelpFormatter,
        description="F2C ROS 2 pipeline latency at 50 Hz (5 sensors -> belief -> policy) vs a bare 2-hop relay "
                    "chain, plus the belief node's CPU. Run inside: bash scripts/netns.sh python " + PROG,
        epilog="Defaults take about 1.5-2 minutes (2 x (250 warm-up + 1500) ticks at 50 Hz + start-up).\n"
               "examples:\n"
               f"  bash scripts/netns.sh python {PROG}\n"
               f"  bash scripts/netns.sh python {PROG} --executor single\n"
               f"  bash scripts/netns.sh python {PROG} --ticks 300 --warmup 100 --block 100   # quick check")
    p.add_argument("--executor", choices=["events", "single"], default="events",
                   help="rclpy executor of every spinning process (nodes, relay, harness); default events "
                        "(EventsExecutor)")
    p.add_argument("--ticks", type=int, default=1500, help="measured ticks per side after warm-up (default 1500)")
    p.add_argument("--warmup", type=int, default=250, help="warm-up ticks per side, discarded (default 250)")
    p.add_argument("--block", type=int, default=250,
                   help="ticks per alternating pipeline / bare-chain block (default 250 = 5 s at 50 Hz)")
    p.add_argument("--rate", type=float, default=None, help="ticks per wall second (default: the scenario's tick_hz)")
    p.add_argument("--obs", choices=["rollout", "random"], default="rollout",
                   help="observations: a BipedalWalker-v3 rollout with seeded random actions (default) or random "
                        "plausible values")
    p.add_argument("--seed", type=int, default=0, help="seed of the rollout, the model and the policy (default 0)")
    p.add_argument("--scenario", type=Path, default=ROOT / "config" / "bipedal_ros.yaml",
                   help="scenario YAML (default config/bipedal_ros.yaml)")
    p.add_argument("--chain-depth", type=int, default=100,
                   help="keep-last depth of the bare chain's reliable QoS (default 100, like the scenario's reliable)")
    p.add_argument("--discovery-timeout", type=float, default=120.0,
                   help="seconds to wait for all processes to start and match (default 120)")
    p.add_argument("--out-dir", type=Path, default=OUT_DIR, help="where the JSON, PNG and logs go (bench/out)")
    p.add_argument("--breakdown", action="store_true",
                   help="also subscribe to the belief topic to split the pipeline latency at the belief's publish "
                        "time (adds a second belief reader, so off by default)")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG")
    p.add_argument("--fused-policy", action="store_true",
                   help="the policy runs inside the belief node (f2c launch --fused-policy): one DDS hop less")
    p.add_argument("--observe", choices=["log", "subscribe"], default="log",
                   help="how the harness learns the publish times: log = the sensors (-p publish_log:=) and the "
                        "chain publisher write them (wall time just before publish), so every sensor topic and the "
                        "chain's first hop have exactly one reader, as in production (default); subscribe = the "
                        "harness also subscribes to them and takes the DDS source timestamps (a second reader and "
                        "its CPU on the measured path)")
    p.add_argument("--no-raw-views", action="store_true",
                   help="belief node with -p raw_views:=false (deserialise every view message; for comparison)")
    p.add_argument("--sensor-param", action="append", default=[], metavar="[VIEW:]NAME:=VALUE",
                   help="extra ROS parameter for every sensor process, e.g. raw_observation:=false, or for one "
                        "view's sensor, e.g. lidar:latency_s:=0.04 (repeatable; for A/B comparisons)")
    p.add_argument("--belief-param", action="append", default=[], metavar="NAME:=VALUE",
                   help="extra ROS parameter of the belief node, e.g. history_s:=0.2, view_information:=true, "
                        "virtual_views:=lidar (repeatable; see f2c-belief --help)")
    return p


def sensor_params(specs: list[str], view: str) -> list[str]:
    """``-p`` arguments of one view's sensor from ``--sensor-param`` (``NAME:=VALUE`` for all, ``VIEW:NAME:=VALUE``
    for one)."""
    out = []
    for kv in specs:
        name, sep, value = kv.partition(":=")
        if not sep:
            raise SystemExit(f"--sensor-param {kv!r}: expected [VIEW:]NAME:=VALUE")
        who, colon, name = name.rpartition(":")
        if not colon or who == view:
            out += ["-p", f"{name}:={value}"]
    return out


def make_models(folder: Path, scen: Any, seed: int) -> tuple[Path, Path]:
    """A random MV-SSM checkpoint for the scenario's views (default architecture) and an untrained PPO zip on
    Box(latent_dim) -> Box(4)."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO

    from f2c_core.checkpoint import save_checkpoint
    from f2c_core.mvssm import MVSSM, ModelConfig

    torch.manual_seed(seed)
    cfg = ModelConfig()
    model = MVSSM(scen.views, scen.sim.action_dim, cfg)
    ckpt = folder / "f2c_random.pt"
    save_checkpoint(ckpt, model, "f2c", {})
    D, A = cfg.latent_dim, scen.sim.action_dim

    class Latent(gym.Env):
        """Only carries the policy's spaces."""

        observation_space = gym.spaces.Box(-np.inf, np.inf, (D,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (A,), np.float32)

        def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
            return np.zeros(D, np.float32), {}

        def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
            return np.zeros(D, np.float32), 0.0, True, False, {}

    zip_path = folder / "ppo_tiny.zip"
    PPO("MlpPolicy", Latent(), n_steps=64, batch_size=64, seed=seed, device="cpu").save(zip_path)
    return ckpt, zip_path


@dataclass
class Rollout:
    """Observations per tick and the ticks where episodes start / end."""

    obs: np.ndarray
    starts: set[int]
    ends: set[int]


def make_rollout(n: int, kind: str, seed: int, max_steps: int) -> Rollout:
    """``n`` ticks of BipedalWalker-v3 observations (seeded random actions, episodes reset as the simulator
    does: the reset observation is a tick of its own) or random plausible observations."""
    if kind == "random":
        rng = np.random.default_rng(seed)
        obs = rng.normal(0, 0.5, size=(n, 24)).astype(np.float32)
        obs[:, [8, 13]] = rng.integers(0, 2, size=(n, 2))
        obs[:, 14:] = rng.uniform(0, 1, size=(n, 10))
        return Rollout(obs, {0}, set())
    import gymnasium as gym

    env = gym.make("BipedalWalker-v3", max_episode_steps=max_steps)
    env.action_space.seed(seed)
    out, starts, ends = [], set(), set()
    episode = 0
    o, _ = env.reset(seed=seed)
    starts.add(0)
    out.append(o)
    while len(out) < n:
        o, _, term, trunc, _ = env.step(env.action_space.sample())
        out.append(o)
        if term or trunc:
            ends.add(len(out) - 1)
            episode += 1
            if len(out) < n:
                o, _ = env.reset(seed=seed + episode)
                starts.add(len(out))
                out.append(o)
    env.close()
    return Rollout(np.asarray(out[:n], np.float32), starts, ends)


# ---------------------------------------------------------------------------------------------- the harness
@dataclass
class Records:
    """What the harness saw, by tick index (pipeline) or chain stamp (bare chain)."""

    tick_pub: dict[int, int] = field(default_factory=dict)
    sensor_src: dict[int, dict[str, int]] = field(default_factory=lambda: defaultdict(dict))
    sensor_recv: dict[int, dict[str, int]] = field(default_factory=lambda: defaultdict(dict))
    action_recv: dict[int, int] = field(default_factory=dict)
    action_src: dict[int, int] = field(default_factory=dict)
    belief_src: dict[int, int] = field(default_factory=dict)
    chain_src: dict[int, int] = field(default_factory=dict)
    chain_recv: dict[int, int] = field(default_factory=dict)
    no_source_ts: int = 0
    contacts_offset: int | None = None
    contacts_disagree: int = 0
    duplicates: int = 0


class Harness:
    """The simulator stand-in and measuring end: publishers of the sim topics, raw MessageInfo subscriptions
    to the sensor topics, the action topic and both ends of the bare chain."""

    fused_policy = False  # the policy runs inside the belief node (no belief subscriber needed)

    def __init__(self, rclpy: Any, scen: Any, rollout: Rollout, executor_kind: str, chain_depth: int,
                 rate: float, breakdown: bool = False, observe: str = "subscribe") -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState

        from f2c_ros.wire import adapters
        from f2c_ros.wire.codecs import codec_for
        from f2c_ros.wire.qos import episode_qos, qos_profile

        self.scen, self.rollout, self.adapters = scen, rollout, adapters
        self.observe = observe
        self.rate = float(rate)
        self.sim_hz = float(scen.tick_hz)
        self.node = rclpy.create_node("bench_harness", start_parameter_services=False)
        t = scen.topics
        self.topics = t
        self.clock_pub = self.node.create_publisher(Clock, t.clock, QoSProfile(depth=10,
                                                    reliability=ReliabilityPolicy.RELIABLE))
        self.obs_pub = self.node.create_publisher(JointState, t.observation, qos_profile("reliable"))
        self.episode_pub = self.node.create_publisher(adapters.get_message_class(adapters.EPISODE_EVENT), t.episode,
                                                      episode_qos())
        self.rec = Records()
        self.latest_tick = -1
        self.next_tick = 0
        self.episode = -1
        self.episode_start = 0                  # tick of the running episode's start (END carries its length)
        self.subs = []
        self.headerless: list[str] = []
        for name, spec in scen.sensors.items():
            cls = codec_for(spec).message_class
            has_header = next(iter(cls.get_fields_and_field_types()), "") == "header"
            if not has_header:
                self.headerless.append(name)
            if observe == "log":
                continue
            self.subs.append(create_info_subscription(self.node, cls, spec.topic, self._sensor_cb(name, has_header),
                                                      qos_profile(spec.qos), raw=True))
        self.action_sub = create_info_subscription(self.node, JointState, t.action, self._on_action,
                                                   qos_profile("reliable"), raw=True)
        self.belief_sub = None
        if breakdown:  # a second reader of the belief: its publish times split the pipeline in two
            self.belief_sub = create_info_subscription(self.node, adapters.get_message_class(adapters.BELIEF),
                                                       t.belief, self._on_belief, qos_profile("reliable"), raw=True)
        self.chain_subs = [
            create_info_subscription(self.node, JointState, CHAIN_B, self._on_chain_b, reliable_qos(chain_depth), True),
        ]
        if observe == "subscribe":
            self.chain_subs.append(create_info_subscription(self.node, JointState, CHAIN_A, self._on_chain_a,
                                                            reliable_qos(chain_depth), True))
        self.executor = make_executor(executor_kind)
        self.executor.add_node(self.node)
        install_stop_signals()  # again: the EventsExecutor sets up signal handling of its own

    # ------------------------------------------------------------------ callbacks (hot path: keep short)
    def _tick_of(self, stamp_ns: int) -> int:
        return int(round(stamp_ns * self.sim_hz / NS))

    def _sensor_cb(self, name: str, has_header: bool) -> Any:
        rec = self.rec

        def callback(data: bytes, info: dict) -> None:
            recv = time.time_ns()
            if has_header:
                stamp = header_stamp_ns(data)
                if stamp is None:
                    return
                k = self._tick_of(stamp)
            else:
                seq = info.get("publication_sequence_number")
                if seq is None or seq <= 0:
                    k = self.latest_tick  # the tick whose observation went out last
                else:
                    if rec.contacts_offset is None:
                        rec.contacts_offset = self.latest_tick - int(seq)
                    k = int(seq) + rec.contacts_offset
                    if k != self.latest_tick:
                        rec.contacts_disagree += 1
            src = int(info.get("source_timestamp") or 0)
            if src <= 0:
                rec.no_source_ts += 1
            if name in rec.sensor_recv[k]:
                rec.duplicates += 1
                return
            rec.sensor_src[k][name] = src
            rec.sensor_recv[k][name] = recv

        return callback

    def _on_action(self, data: bytes, info: dict) -> None:
        recv = time.time_ns()
        stamp = header_stamp_ns(data)
        if stamp is not None:
            k = self._tick_of(stamp)
            self.rec.action_recv.setdefault(k, recv)
            self.rec.action_src.setdefault(k, int(info.get("source_timestamp") or 0))

    def _on_belief(self, data: bytes, info: dict) -> None:
        stamp = header_stamp_ns(data)
        if stamp is not None:
            self.rec.belief_src.setdefault(self._tick_of(stamp), int(info.get("source_timestamp") or 0))

    def _on_chain_a(self, data: bytes, info: dict) -> None:
        stamp = header_stamp_ns(data)
        if stamp is not None:
            self.rec.chain_src[stamp] = int(info.get("source_timestamp") or 0)

    def _on_chain_b(self, data: bytes, info: dict) -> None:
        recv = time.time_ns()
        stamp = header_stamp_ns(data)
        if stamp is not None:
            self.rec.chain_recv.setdefault(stamp, recv)

    # ------------------------------------------------------------------ graph
    def graph_ready(self) -> tuple[bool, str]:
        """Whether every process is up and matched; and what is still missing."""
        n = self.node
        t = self.topics
        missing = []
        if self.obs_pub.get_subscription_count() < len(self.scen.sensors):
            missing.append(f"observation subscribers {self.obs_pub.get_subscription_count()}/{len(self.scen.sensors)}")
        if self.clock_pub.get_subscription_count() < 1 or self.episode_pub.get_subscription_count() < 1:
            missing.append("belief node on /clock and the episode topic")
        readers = 1 if self.observe == "log" else 2
        for name, spec in self.scen.sensors.items():
            if n.count_publishers(spec.topic) < 1 or n.count_subscribers(spec.topic) < readers:
                missing.append(f"sensor {name} (publisher {n.count_publishers(spec.topic)}, subscribers "
                               f"{n.count_subscribers(spec.topic)}/{readers})")
        if n.count_publishers(t.belief) < 1 or (n.count_subscribers(t.belief) < 1 and not self.fused_policy):
            missing.append("belief -> policy")
        # the belief node reads the action topic unless it hosts the policy (then it keeps its own actions)
        action_readers = 1 if self.fused_policy else 2
        if self.action_sub.get_publisher_count() < 1 or n.count_subscribers(t.action) < action_readers:
            missing.append("policy -> action (harness" + ("" if self.fused_policy else " + belief") + ")")
        if (n.count_publishers(CHAIN_A) < 1 or n.count_subscribers(CHAIN_A) < readers
                or self.chain_subs[0].get_publisher_count() < 1):
            missing.append("bare chain (pub -> relay -> harness)")
        return not missing, ", ".join(missing)

    # ------------------------------------------------------------------ driving
    def publish_tick(self, k: int) -> None:
        """Publish tick ``k``'s clock, episode start/end and observation (the simulator's order)."""
        a = self.adapters
        stamp = self.scen.stamp_ns(k)
        obs = self.rollout.obs[k % len(self.rollout.obs)]
        self.clock_pub.publish(a.clock_to_msg(stamp))
        if k in self.rollout.starts:
            self.episode += 1
            self.episode_start = k
            self.episode_pub.publish(a.episode_to_msg(a.EpisodeEvent("start", self.episode, stamp)))
        msg = a.observation_to_msg(obs, stamp)
        self.latest_tick = k
        self.rec.tick_pub[k] = time.time_ns()
        self.obs_pub.publish(msg)
        if k in self.rollout.ends:
            self.episode_pub.publish(a.episode_to_msg(a.EpisodeEvent("end", self.episode, stamp, 0.0,
                                                                     k - self.episode_start)))

    def run_pipeline_block(self, n_ticks: int, settle_s: float = 0.3) -> list[int]:
        """Publish ``n_ticks`` ticks free-running at ``rate`` Hz wall time; returns their indices."""
        period = 1.0 / self.rate
        ticks = list(range(self.next_tick, self.next_tick + n_ticks))
        self.next_tick += n_ticks
        if self.next_tick > len(self.rollout.obs):
            raise RuntimeError("rollout too short (internal error)")
        t0 = time.monotonic() + period
        for i, k in enumerate(ticks):
            due = t0 + i * period
            while (left := due - time.monotonic()) > 0:
                self.executor.spin_once(timeout_sec=min(left, 0.05))
            self.publish_tick(k)
        spin_for(self.executor, settle_s)
        return ticks


def merge_publish_logs(rec: Records, logs: dict[str, Path], tick_of: Any) -> int:
    """``--observe log``: the sensors' publish logs (stamp, wall ns) -> ``rec.sensor_src`` / ``sensor_recv`` (both
    the publish time: there is no harness receipt). Returns the number of entries read."""
    n = 0
    for name, path in logs.items():
        if not path.exists():
            raise RuntimeError(f"sensor {name} wrote no publish log ({path}); see its log")
        for stamp, wall in np.load(path).tolist():
            k = tick_of(stamp)
            rec.sensor_src[k].setdefault(name, wall)
            rec.sensor_recv[k].setdefault(name, wall)
            n += 1
    return n


def pipeline_latencies(rec: Records, ticks: Sequence[int], views: Sequence[str]) -> dict[str, Any]:
    """Per-tick latencies (ms) from source timestamps and from harness receive times, and the counts."""
    src_lat, recv_lat, hop1 = [], [], []
    to_action_pub, action_hop, to_belief_pub, belief_to_action = [], [], [], []
    incomplete = no_action = 0
    for k in ticks:
        src, recv = rec.sensor_src.get(k, {}), rec.sensor_recv.get(k, {})
        a = rec.action_recv.get(k)
        if a is None:
            no_action += 1
        if len(recv) < len(views):
            incomplete += 1
            continue
        if a is None:
            continue
        last_src = max(src.values())
        if min(src.values()) > 0:
            src_lat.append((a - last_src) / 1e6)
            hop1.extend((recv[v] - src[v]) / 1e6 for v in views)
            if (a_src := rec.action_src.get(k, 0)) > 0:
                to_action_pub.append((a_src - last_src) / 1e6)
                action_hop.append((a - a_src) / 1e6)
                if (b_src := rec.belief_src.get(k, 0)) > 0:
                    to_belief_pub.append((b_src - last_src) / 1e6)
                    belief_to_action.append((a_src - b_src) / 1e6)
        recv_lat.append((a - max(recv.values())) / 1e6)
    return {"source_timestamp": src_lat, "harness_receive": recv_lat, "sensor_hop": hop1,
            "to_action_pub": to_action_pub, "action_hop": action_hop, "to_belief_pub": to_belief_pub,
            "belief_to_action_pub": belief_to_action,
            "incomplete_ticks": incomplete, "ticks_without_action": no_action, "ticks": len(ticks)}


def chain_latencies(rec: Records, stamps: Sequence[int]) -> dict[str, Any]:
    """Bare chain latencies (ms): final receive - source timestamp of hop 1, and - the header stamp."""
    src_lat, hdr_lat = [], []
    lost = 0
    for s in stamps:
        r = rec.chain_recv.get(s)
        if r is None:
            lost += 1
            continue
        hdr_lat.append((r - s) / 1e6)
        src = rec.chain_src.get(s, 0)
        if src > 0:
            src_lat.append((r - src) / 1e6)
    return {"source_timestamp": src_lat, "header_stamp": hdr_lat, "lost": lost, "messages": len(stamps)}


# ---------------------------------------------------------------------------------------------- plot
def plot(path: Path, pipe_ms: Sequence[float], bare_ms: Sequence[float], title: str) -> None:
    """Histogram (log count) and CDF of both latency sets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    upper = min(max([*pipe_ms, *bare_ms, TARGET_P99_MS]) * 1.05, 4 * TARGET_P99_MS)
    bins = np.linspace(0, upper, 121)
    for data, label, color in ((pipe_ms, "pipeline: last sensor -> action", "C0"),
                               (bare_ms, "bare 2-hop relay chain", "C1")):
        if not len(data):
            continue
        x = np.sort(np.asarray(data))
        ax1.hist(np.clip(x, 0, bins[-1]), bins=bins, alpha=0.6, label=label, color=color)
        ax2.plot(x, np.arange(1, len(x) + 1) / len(x), label=f"{label} (p50 {np.median(x):.2f} ms)", color=color)
        ax2.axvline(np.percentile(x, 99), color=color, ls=":", lw=1)
    ax1.set_yscale("log")
    ax1.set_xlabel("latency [ms] (last bin: everything above)")
    ax1.set_ylabel("ticks")
    ax1.axvline(TARGET_P99_MS, color="k", ls="--", lw=1, label=f"p99 target {TARGET_P99_MS} ms")
    ax1.legend(fontsize=8)
    ax2.set_xscale("log")
    ax2.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _pos: f"{v:g}"))
    ax2.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax2.set_xticks([v for v in (0.2, 0.5, 1, 2, 5, 10, 20, 50, 100) if v <= max([*pipe_ms, *bare_ms, 1.0]) * 1.5])
    ax2.set_xlabel("latency [ms] (log)")
    ax2.set_ylabel("fraction of ticks")
    ax2.axvline(TARGET_P99_MS, color="k", ls="--", lw=1)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------- main
def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; returns 0 (targets are reported, not enforced), 1 when the measurement failed."""
    args = build_parser().parse_args(argv)
    if min(args.ticks, args.block) < 1 or args.warmup < 0:
        build_parser().error("--ticks and --block must be >= 1, --warmup >= 0")
    require_private_netns(PROG)
    install_stop_signals()
    from f2c_ros.scenario import load_scenario

    scen = load_scenario(args.scenario)
    rate = float(args.rate or scen.tick_hz)
    views = scen.view_names
    log_dir = args.out_dir / "logs_ros_latency"
    info_start = machine_info()
    print(f"{PROG}: executor {args.executor}, {rate:g} Hz, {args.warmup} warm-up + {args.ticks} measured ticks per "
          f"side in blocks of {args.block}; load average {info_start['loadavg']} on {info_start['cpus']} CPUs",
          flush=True)

    n_obs = args.warmup + 2 * args.ticks + 2 * args.block  # room for blocks added to replace incomplete ticks
    rollout = make_rollout(n_obs, args.obs, args.seed, scen.sim.max_episode_steps)
    tmp = tempfile.TemporaryDirectory(prefix="bench_ros_latency_")
    ckpt, policy = make_models(Path(tmp.name), scen, args.seed)
    ex = ["-p", f"executor:={args.executor}"]
    sc = ["-p", f"scenario:={args.scenario}"]
    children = Children(log_dir)
    rclpy = None
    harness: Harness | None = None
    try:
        sensors = {}
        pub_logs: dict[str, Path] = {}
        log_dir.mkdir(parents=True, exist_ok=True)
        for name in views:
            plog = []
            if args.observe == "log":
                pub_logs[name] = log_dir / f"publish_log_{name}.npy"
                pub_logs[name].unlink(missing_ok=True)
                plog = ["-p", f"publish_log:={pub_logs[name]}"]
            sensors[f"sensor_{name}"] = children.start(
                f"sensor_{name}", ["-m", "f2c_ros.nodes.sensor", "--ros-args", *sc, "-p", f"view:={name}", *plog, *ex,
                                   *sensor_params(args.sensor_param, name)])
        fused = ["-p", f"policy:={policy}"] if args.fused_policy else []
        belief = children.start("belief", ["-m", "f2c_ros.nodes.belief_node", "--ros-args", *sc, "-p", f"model:={ckpt}",
                                           *fused, "-p", f"raw_views:={str(not args.no_raw_views).lower()}", *ex,
                                           *[a for kv in args.belief_param for a in ("-p", kv)]])
        pol = None if args.fused_policy else children.start(
            "policy", ["-m", "f2c_ros.nodes.policy_node", "--ros-args", *sc, "-p", f"policy:={policy}",
                       "-p", "vecnormalize:=none", *ex])
        common = str(Path(__file__).resolve().parent / "ros_bench_common.py")
        relay = children.start("relay", [common, "relay", "--src", CHAIN_A, "--dst", CHAIN_B, "--depth",
                                         str(args.chain_depth), "--executor", args.executor])
        chain_pub = children.start("chain_pub", [common, "chain-pub", "--topic", CHAIN_A, "--rate", str(rate),
                                                 "--depth", str(args.chain_depth),
                                                 "--min-subs", "1" if args.observe == "log" else "2",
                                                 "--wait", str(args.discovery_timeout)], pipe=True)
        rclpy = init_rclpy()
        harness = Harness(rclpy, scen, rollout, args.executor, args.chain_depth, rate, args.breakdown, args.observe)
        harness.fused_policy = args.fused_policy
        t_disc = time.monotonic()
        deadline = t_disc + args.discovery_timeout
        ready, missing = harness.graph_ready()
        next_note = t_disc + 10
        while not ready:
            children.check_alive()
            if time.monotonic() > deadline:
                raise RuntimeError(f"the graph did not come up within {args.discovery_timeout} s: missing {missing}")
            if time.monotonic() > next_note:
                print(f"  waiting for the graph: {missing}", flush=True)
                next_note += 10
            harness.executor.spin_once(timeout_sec=0.1)
            ready, missing = harness.graph_ready()
        def spin_a_little() -> None:
            harness.executor.spin_once(timeout_sec=0.01)

        chain_pub.expect("READY", timeout=args.discovery_timeout, idle=spin_a_little)
        print(f"graph up and matched after {time.monotonic() - t_disc:.1f} s", flush=True)

        procs = {"belief": belief, **({"policy": pol} if pol is not None else {}), **sensors, "relay": relay,
                 "chain_pub": chain_pub}
        cpu_pipe: dict[str, float] = defaultdict(float)
        cpu_bare: dict[str, float] = defaultdict(float)
        wall = {"pipeline": 0.0, "bare": 0.0}

        def cpu_now() -> dict[str, float]:
            out = {name: c.cpu_seconds() or 0.0 for name, c in procs.items()}
            t = os.times()
            out["harness"] = t.user + t.system
            return out

        def run_block(kind: str, n: int, measured: bool) -> list[int]:
            before, t0 = cpu_now(), time.monotonic()
            if kind == "pipeline":
                ids = harness.run_pipeline_block(n)
            else:
                known = set(harness.rec.chain_recv) | set(harness.rec.chain_src)
                chain_pub.send(f"run {n}")
                chain_pub.expect("DONE", timeout=n / rate + 30, idle=spin_a_little)
                spin_for(harness.executor, 0.3)
                ids = sorted((set(harness.rec.chain_recv) | set(harness.rec.chain_src)) - known)
                # sent but seen on neither hop: counted as lost by the totals below
            dt = time.monotonic() - t0
            children.check_alive()
            if measured:
                after = cpu_now()
                acc = cpu_pipe if kind == "pipeline" else cpu_bare
                for name in after:
                    acc[name] += after[name] - before[name]
                wall[kind] += dt
            return ids

        def complete(ticks: Sequence[int]) -> int:
            """Ticks measured so far (log mode: with an action; the publish logs are read at the end)."""
            if args.observe == "log":
                return sum(1 for k in ticks if k in harness.rec.action_recv)
            return len(pipeline_latencies(harness.rec, ticks, views)["harness_receive"])

        # warm-up
        print(f"warm-up: {args.warmup} pipeline ticks, {args.warmup} bare-chain messages", flush=True)
        if args.warmup:
            warm = run_block("pipeline", args.warmup, False)
            if not complete(warm):
                raise RuntimeError("no complete tick (5 sensor messages + action) during warm-up; logs in "
                                   f"{log_dir}\nbelief:\n{belief.tail()}\npolicy:\n"
                                   f"{pol.tail() if pol else '(in the belief node)'}")
            run_block("bare", args.warmup, False)
        pipe_ticks: list[int] = []
        bare_stamps: list[int] = []
        bare_sent = 0
        for block in range(1, 2 * (args.ticks // args.block + 2) + 1):  # extra blocks replace incomplete ticks
            need_pipe = args.ticks - complete(pipe_ticks)
            need_bare = args.ticks - len(chain_latencies(harness.rec, bare_stamps)["header_stamp"])
            if need_pipe <= 0 and need_bare <= 0:
                break
            if need_pipe > 0:
                pipe_ticks += run_block("pipeline", min(args.block, need_pipe), True)
            if need_bare > 0:
                n = min(args.block, need_bare)
                bare_stamps += run_block("bare", n, True)
                bare_sent += n
            n_pipe = complete(pipe_ticks)
            n_bare = len(chain_latencies(harness.rec, bare_stamps)["header_stamp"])
            print(f"  block {block}: pipeline {n_pipe} complete ticks, bare chain {n_bare} messages", flush=True)
        info_end = machine_info()
    finally:
        codes = children.stop_all()
        if harness is not None:
            harness.executor.shutdown()
            harness.node.destroy_node()
        if rclpy is not None:
            rclpy.try_shutdown()
        tmp.cleanup()
    print(f"children stopped: {codes}", flush=True)
    if args.observe == "log":
        n_logged = merge_publish_logs(harness.rec, pub_logs, harness._tick_of)
        print(f"publish logs: {n_logged} sensor messages from {len(pub_logs)} sensors", flush=True)

    # ------------------------------------------------------------------ results
    pipe = pipeline_latencies(harness.rec, pipe_ticks, views)
    bare = chain_latencies(harness.rec, bare_stamps)
    bare["lost"] += max(0, bare_sent - len(bare_stamps))
    bare["messages"] = bare_sent
    use_src = bool(pipe["source_timestamp"]) and len(pipe["source_timestamp"]) == len(pipe["harness_receive"])
    method = "source_timestamp" if use_src else "harness_receive"
    pipe_ms = pipe[method]          # log mode: both hold the logged publish times
    if args.observe == "log":
        method = "publish_log"
    bare_ms = bare["source_timestamp"] if use_src and bare["source_timestamp"] else bare["header_stamp"]
    s_pipe, s_bare = stats_ms(pipe_ms), stats_ms(bare_ms)
    s_pipe_alt = stats_ms(pipe["harness_receive" if use_src else "source_timestamp"])
    s_bare_alt = stats_ms(bare["header_stamp"])
    s_hop = stats_ms(pipe["sensor_hop"])
    ratio = (s_pipe["p50"] / s_bare["p50"]) if s_pipe["p50"] and s_bare["p50"] else None
    cpu = {name: 100.0 * sec / wall["pipeline"] for name, sec in cpu_pipe.items()} if wall["pipeline"] else {}
    cpu_b = {name: 100.0 * sec / wall["bare"] for name, sec in cpu_bare.items()} if wall["bare"] else {}

    print()
    print(f"End-to-end latency [ms], executor {args.executor}, {rate:g} Hz; publish time = "
          + ("wall time just before publish, from the sensors' and the chain publisher's logs (one reader per "
             "topic)" if args.observe == "log" else "DDS source timestamp (MessageInfo)" if use_src else
             "harness receive time (no source timestamps)"))
    log_mode = args.observe == "log"
    rows = [
        ["pipeline: last sensor pub -> action at harness", *(fmt(s_pipe[k]) for k in ("p50", "p90", "p99", "max")),
         s_pipe["n"]],
        ["bare 2-hop chain: pub -> relay -> harness", *(fmt(s_bare[k]) for k in ("p50", "p90", "p99", "max")),
         s_bare["n"]],
    ]
    if not log_mode:
        rows += [
            ["(check) pipeline from harness receive of last sensor" if use_src else
             "(check) pipeline, source timestamps", *(fmt(s_pipe_alt[k]) for k in ("p50", "p90", "p99", "max")),
             s_pipe_alt["n"]],
            ["(check) bare chain from header stamp", *(fmt(s_bare_alt[k]) for k in ("p50", "p90", "p99", "max")),
             s_bare_alt["n"]],
            ["(context) one hop: sensor -> harness", *(fmt(s_hop[k]) for k in ("p50", "p90", "p99", "max")),
             s_hop["n"]],
        ]
    parts = {("last sensor pub -> action pub (belief + policy in one node, 1 hop)" if args.fused_policy else
              "last sensor pub -> action pub (belief + policy, 2 hops)"): "to_action_pub",
             "action pub -> harness callback (1 hop)": "action_hop",
             "last sensor pub -> belief pub (1 hop + fusion)": "to_belief_pub",
             "belief pub -> action pub (1 hop + policy)": "belief_to_action_pub"}
    s_parts = {key: stats_ms(pipe[key]) for key in parts.values()}
    for label, key in parts.items():
        if s_parts[key]["n"]:
            rows.append([f"(part) {label}", *(fmt(s_parts[key][k]) for k in ("p50", "p90", "p99", "max")),
                         s_parts[key]["n"]])
    print_table(["path", "p50", "p90", "p99", "max", "n"], rows)
    print()
    ok_ratio = ratio is not None and ratio <= TARGET_RATIO
    ok_p99 = s_pipe["p99"] is not None and s_pipe["p99"] <= TARGET_P99_MS
    ok_cpu = "belief" in cpu and cpu["belief"] <= TARGET_BELIEF_CPU
    print_table(["target", "measured", "goal", "met"], [
        ["p50(pipeline) / p50(bare 2-hop)", fmt(ratio, 2), f"<= {TARGET_RATIO}", "yes" if ok_ratio else "NO"],
        ["p99(pipeline) [ms]", fmt(s_pipe["p99"], 2), f"<= {TARGET_P99_MS}", "yes" if ok_p99 else "NO"],
        ["belief node CPU [% of one core]", fmt(cpu.get("belief"), 1), f"<= {TARGET_BELIEF_CPU}",
         "yes" if ok_cpu else "NO"],
    ])
    print()
    print(f"CPU [% of one core] over the measured blocks (pipeline {wall['pipeline']:.1f} s, bare chain "
          f"{wall['bare']:.1f} s):")
    print_table(["process", "pipeline blocks", "bare-chain blocks"],
                [[name, fmt(cpu.get(name), 1), fmt(cpu_b.get(name), 1)] for name in sorted(cpu)])
    print()
    print(f"pipeline ticks: {pipe['ticks']} published, {pipe['incomplete_ticks']} without all 5 sensor messages, "
          f"{pipe['ticks_without_action']} without an action; bare chain: {bare['messages']} sent, {bare['lost']} "
          f"not received; messages without source timestamp {harness.rec.no_source_ts}; headerless views "
          f"{harness.headerless} matched by sequence number ({harness.rec.contacts_disagree} disagreed with the "
          f"latest-tick rule); duplicates {harness.rec.duplicates}")
    print(f"load average: start {info_start['loadavg']}, end {info_end['loadavg']} ({info_start['cpus']} CPUs)")
    summaries = [line.strip() for c in (belief, pol) if c is not None for line in c.output().splitlines()
                 if line.startswith(("f2c-belief:", "f2c-policy:"))]
    for line in summaries:
        print(f"node summary: {line}")

    result = {
        "benchmark": "ros_latency", "executor": args.executor, "rate_hz": rate, "warmup": args.warmup,
        "ticks_requested": args.ticks, "block": args.block, "obs": args.obs, "seed": args.seed,
        "publish_time_method": method, "observe": args.observe, "fused_policy": bool(args.fused_policy),
        "raw_views": not args.no_raw_views, "sensor_params": args.sensor_param, "belief_params": args.belief_param,
        "pipeline": {**s_pipe, "check_other_method": s_pipe_alt, "sensor_hop": s_hop, "parts": s_parts,
                     "ticks": pipe["ticks"], "incomplete_ticks": pipe["incomplete_ticks"],
                     "ticks_without_action": pipe["ticks_without_action"]},
        "bare_2hop": {**s_bare, "check_header_stamp": s_bare_alt, "messages": bare["messages"], "lost": bare["lost"],
                      "method": "source_timestamp" if use_src and bare["source_timestamp"] else "header_stamp"},
        "ratio_p50": ratio,
        "targets": {"ratio_p50": {"goal": TARGET_RATIO, "met": ok_ratio},
                    "pipeline_p99_ms": {"goal": TARGET_P99_MS, "met": ok_p99},
                    "belief_cpu_percent": {"goal": TARGET_BELIEF_CPU, "met": ok_cpu}},
        "cpu_percent_of_one_core": {"pipeline_blocks": cpu, "bare_blocks": cpu_b, "wall_s": wall},
        "diagnostics": {"no_source_timestamp": harness.rec.no_source_ts, "headerless_views": harness.headerless,
                        "contacts_disagree": harness.rec.contacts_disagree, "duplicates": harness.rec.duplicates},
        "node_summaries": summaries,
        "machine": {"start": info_start, "end": info_end},
        "latencies_ms": {"pipeline": [round(x, 4) for x in pipe_ms], "bare_2hop": [round(x, 4) for x in bare_ms]},
    }
    out_json = args.out_dir / "ros_latency.json"
    save_json(out_json, result)
    print(f"wrote {out_json}")
    if not args.no_plot:
        out_png = args.out_dir / "ros_latency.png"
        plot(out_png, pipe_ms, bare_ms,
             f"F2C pipeline vs bare 2-hop chain, {args.executor} executor, {rate:g} Hz, p50 ratio {fmt(ratio, 2)}, "
             f"pipeline p99 {fmt(s_pipe['p99'], 2)} ms, belief CPU {fmt(cpu.get('belief'), 1)} %")
        print(f"wrote {out_png}")
    return 0 if s_pipe["n"] and s_bare["n"] else 1


if __name__ == "__main__":
    sys.exit(run_main(main, PROG))

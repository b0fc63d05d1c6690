"""Belief node (f2c-belief) and policy node (f2c-policy).

Plain-logic tests (LatentPolicy: the policy input equals BeliefObservation's in gym, VecNormalize, errors)
need no graph. Graph tests start the real nodes as subprocesses and drive them from the test process; they
are skipped unless the run is inside ``scripts/netns.sh`` (private network namespace + /dev/shm):

    source scripts/env.sh && bash scripts/netns.sh python -m pytest -q tests/test_belief_node.py
"""
from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from f2c_core.checkpoint import save_checkpoint
from f2c_core.fast_step import NumpyBeliefFilter
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.views import load_views
from f2c_ros.belief_core import BeliefCore
from f2c_ros.latent_policy import LatentPolicy, PolicyError, vecnormalize_path_for
from f2c_ros.wire.codecs import codec_for

from .ros_helpers import (
    ROOT,
    MessageCollector,
    in_private_netns,
    start_context,
    start_node,
    stop_node,
    wait_for_output,
    wait_for_subscribers,
    wait_until,
)

VIEWS_YAML = ROOT / "config" / "bipedal.yaml"
SCENARIO_YAML = ROOT / "config" / "bipedal_ros.yaml"
LATENT = 8
NS = 1_000_000_000


# ---------------------------------------------------------------------------------------------- fixtures
def _random_model(seed: int = 0, latent: int = LATENT) -> MVSSM:
    torch.manual_seed(seed)
    views = load_views(VIEWS_YAML)
    model = MVSSM(views, 4, ModelConfig(latent_dim=latent, hidden_dim=32)).eval()
    with torch.no_grad():
        V, d = len(model.vector_views), model.d_max
        mean, std = 0.3 * torch.randn(V, d), 0.5 + torch.rand(V, d)
        for i, v in enumerate(model.vector_views):
            if v.kind == "binary":
                mean[i], std[i] = 0.0, 1.0
        model.set_normalization(mean, std)
    return model


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("belief") / "random_f2c.pt"
    save_checkpoint(path, _random_model(), "f2c", {"note": "random weights, test only"})
    return path


class _LatentEnv(gym.Env):
    """Spaces of a latent policy: Box(obs_dim) belief input, BipedalWalker's Box(-1, 1, (4,)) action."""

    def __init__(self, obs_dim: int = 24) -> None:
        self.observation_space = spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        return np.zeros(self.observation_space.shape, np.float32), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        return np.zeros(self.observation_space.shape, np.float32), 0.0, False, False, {}


def _tiny_ppo(path: Path, obs_dim: int = 24, vecnormalize: bool = True, seed: int = 0) -> Path:
    """An untrained PPO (random init) saved as ``path`` (+ VecNormalize statistics with random mean/var)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = DummyVecEnv([lambda: _LatentEnv(obs_dim)])
    if vecnormalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True)
        rng = np.random.default_rng(seed)
        venv.obs_rms.mean = rng.normal(size=obs_dim)
        venv.obs_rms.var = rng.uniform(0.5, 2.0, size=obs_dim)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=seed, device="cpu")
    model.save(str(path))
    if vecnormalize:
        venv.save(str(vecnormalize_path_for(path)))
    return path


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _tiny_ppo(tmp_path_factory.mktemp("policy") / "latent_ppo.zip")


# ---------------------------------------------------------------------------------------------- plain logic
@pytest.mark.parametrize("use_variance", [False, True])
def test_policy_input_equals_belief_observation_in_gym(use_variance):
    """gym (BeliefObservation over BipedalWalker) vs the ROS path (BeliefCore -> belief message -> LatentPolicy):
    the policy input is bit-identical at every step."""
    from stable_baselines3 import PPO

    from sim_bridges.bipedal.env import BeliefObservation, MultiViewObservation

    model = _random_model(seed=1, latent=24)
    gym_env = BeliefObservation(MultiViewObservation(gym.make("BipedalWalker-v3"), VIEWS_YAML), model,
                                use_variance=use_variance)
    views_env = MultiViewObservation(gym.make("BipedalWalker-v3"), VIEWS_YAML)   # same seed: same views
    core = BeliefCore(model.views, NumpyBeliefFilter.from_model(model), 0.03, 0.005)
    ppo = PPO("MlpPolicy", _LatentEnv(48 if use_variance else 24), device="cpu", seed=0)
    policy = LatentPolicy(ppo, None, use_variance=None)
    rng = np.random.default_rng(0)
    obs_gym, _ = gym_env.reset(seed=3)
    views, _ = views_env.reset(seed=3)
    core.reset(start_ns=0)
    for k in range(40):
        t = k * 20_000_000
        for name, x in views.items():
            assert core.on_view(name, x, None if name == "contacts" else t, 0, t) is None
        mean, var, mask = core.tick(t)
        assert mask.all()
        position, effort = mean.astype(np.float64), var            # what the belief message carries
        obs_ros = policy.observation(position, effort)
        assert obs_ros.dtype == np.float32 and obs_ros.shape == obs_gym.shape
        np.testing.assert_array_equal(obs_ros, obs_gym)
        a = rng.uniform(-1.2, 1.2, 4).astype(np.float32)           # gym and the core both clip to [-1, 1]
        core.on_action(a, t)
        obs_gym, *_ = gym_env.step(a)
        views, *_ = views_env.step(np.clip(a, -1, 1))
    assert policy.use_variance is use_variance


def test_policy_act_uses_vecnormalize_and_is_deterministic(tiny_policy):
    from stable_baselines3 import PPO

    policy = LatentPolicy.load(tiny_policy)
    assert policy.vecnormalize is not None and policy.obs_dim == 24
    ppo = PPO.load(str(tiny_policy), device="cpu")
    vn = policy.vecnormalize
    rng = np.random.default_rng(1)
    for _ in range(5):
        mean = rng.normal(size=24).astype(np.float32).astype(np.float64)
        a = policy.act(mean, np.ones(24))
        ref, _ = ppo.predict(vn.normalize_obs(mean.astype(np.float32)), deterministic=True)
        np.testing.assert_allclose(a, np.clip(ref, -1, 1).astype(np.float32), rtol=0, atol=1e-5)  # numpy actor
        np.testing.assert_array_equal(a, policy.act(mean, np.ones(24)))
        assert a.shape == (4,) and np.all(np.abs(a) <= 1)
    assert LatentPolicy.load(tiny_policy, "none").vecnormalize is None


@pytest.mark.parametrize("mean, var, use_variance, reason", [
    (np.zeros(23), np.ones(23), None, "wrong_length"),
    (np.zeros(12), np.ones(12), False, "wrong_length"),
    (np.full(24, np.nan), np.ones(24), None, "non_finite"),
    (np.zeros(12), np.zeros(12), True, "non_finite"),           # variance 0: no log
    (np.zeros(12), np.ones(11), True, "wrong_length"),
])
def test_policy_rejects_beliefs_that_do_not_fit(tiny_policy, mean, var, use_variance, reason):
    policy = LatentPolicy.load(tiny_policy, use_variance=use_variance)
    with pytest.raises(PolicyError) as err:
        policy.act(mean, var)
    assert err.value.reason == reason


def test_policy_auto_variance_from_input_size(tmp_path):
    path = _tiny_ppo(tmp_path / "p48.zip", obs_dim=48, vecnormalize=False)
    policy = LatentPolicy.load(path)
    assert policy.vecnormalize is None
    obs = policy.observation(np.zeros(24), np.full(24, np.e))
    np.testing.assert_array_equal(obs[24:], np.ones(24, np.float32))
    assert policy.use_variance is True


def test_policy_missing_files(tmp_path, tiny_policy):
    with pytest.raises(FileNotFoundError, match="policy not found"):
        LatentPolicy.load(tmp_path / "nope.zip")
    with pytest.raises(FileNotFoundError, match="VecNormalize"):
        LatentPolicy.load(tiny_policy, tmp_path / "nope.pkl")


@pytest.mark.parametrize("module", ["f2c_ros.nodes.belief_node", "f2c_ros.nodes.policy_node"])
def test_help_lists_the_parameters(module):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, cwd=ROOT,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert "ROS parameters" in out.stdout and "scenario" in out.stdout and "executor" in out.stdout


# ---------------------------------------------------------------------------------------------- graph
@pytest.fixture(scope="module")
def ctx() -> Any:
    if not in_private_netns():
        pytest.skip("ROS graph tests run only inside scripts/netns.sh (private network namespace)")
    import rclpy

    context = start_context()
    yield context
    rclpy.shutdown(context=context)


class _Driver:
    """The test process as simulator + sensors + policy: publishes /clock, the 5 view topics, the episode
    topic and actions per the contract; keeps the reference filter fed with exactly what the node should see."""

    def __init__(self, ctx: Any, model: MVSSM) -> None:
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_srvs.srv import Trigger

        from f2c_msgs.msg import EpisodeEvent
        from f2c_ros.scenario import load_scenario
        from f2c_ros.wire.qos import episode_qos, qos_profile

        self.scen = load_scenario(SCENARIO_YAML)
        self.node = Node("test_driver", context=ctx, start_parameter_services=False)
        self.clock = self.node.create_publisher(Clock, self.scen.topics.clock,
                                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.sensors = {n: self.node.create_publisher(_msg_class(s), s.topic, qos_profile(s.qos))
                        for n, s in self.scen.sensors.items()}
        self.action = self.node.create_publisher(JointState, self.scen.topics.action, qos_profile("reliable"))
        self.episode = self.node.create_publisher(EpisodeEvent, self.scen.topics.episode, episode_qos())
        self.reset_client = self.node.create_client(Trigger, "/f2c_belief/reset")
        self.ref = NumpyBeliefFilter.from_model(model)
        self.window_ns = int(self.scen.belief.window_s * NS)
        self.last = {n: None for n in self.scen.view_names}
        self.values: dict[str, np.ndarray] = {}
        self.prev = np.zeros(4, np.float32)
        self.rng = np.random.default_rng(0)

    def publishers(self) -> list[Any]:
        return [self.clock, self.action, self.episode, *self.sensors.values()]

    def publish_views(self, t: int, names: list[str]) -> None:

        for n in names:
            x = self.rng.normal(size=self.scen.sensors[n].view.size).astype(np.float32)
            if n == "contacts":
                x = (x > 0).astype(np.float32)
            self.sensors[n].publish(codec_for(self.scen.sensors[n]).to_msg(x, t))
            self.last[n], self.values[n] = t, x

    def expected(self, t: int) -> tuple[np.ndarray, np.ndarray, list[bool]]:
        present = [s is not None and t - self.window_ns < s <= t for s in self.last.values()]
        vec, m = self.ref.pack({n: self.values[n] for n, p in zip(self.last, present) if p})
        mean, logvar = self.ref.step(self.prev, vec, m)
        return mean.copy(), np.exp(logvar.astype(np.float64)), present


def _msg_class(spec: Any) -> type:
    from f2c_ros.wire.ros_env import get_message_class

    return get_message_class(spec.type)


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * NS + int(msg.header.stamp.nanosec)


def _view_status(diag: Any, view: str) -> Any:
    return next(s for s in diag.status if s.name.endswith(f": {view}"))


def _kv(status: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.parametrize("executor", ["events", "single"])
def test_belief_node_graph(ctx, checkpoint, tmp_path, executor):
    """Lockstep ticks with all 5 views; lidar stops (masked, one wait_s, WARN/STALE with missing counts) and
    comes back (OK); a malformed message is counted; ~/reset; a second episode starts; the belief
    (f2c_msgs/Belief) equals the reference filter at every tick, with the node's tick counter, the episode
    index, the scenario's views and which of them were fused."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header
    from std_srvs.srv import Trigger

    from f2c_msgs.msg import Belief
    from f2c_ros.wire import adapters

    wait_s = 0.25
    proc = start_node("f2c_ros.nodes.belief_node", "--ros-args", "-p", f"model:={checkpoint}",
                      "-p", f"wait_s:={wait_s}",
                      "-p", "diagnostics_hz:=20.0", "-p", "stale_after_s:=0.5", "-p", "log_every_s:=0.5",
                      "-p", f"executor:={executor}", log=tmp_path / "belief.log")
    drv = None
    try:
        wait_for_output(proc, "running with", timeout=30)
        drv = _Driver(ctx, _load(checkpoint))
        topics = {drv.scen.topics.belief: Belief, drv.scen.topics.diagnostics: DiagnosticArray}
        with MessageCollector(ctx, topics) as col:
            from rclpy.executors import SingleThreadedExecutor

            spin = SingleThreadedExecutor(context=ctx)
            spin.add_node(drv.node)
            assert wait_for_subscribers(drv.publishers(), timeout=15), "the belief node did not subscribe"
            assert wait_until(lambda: all(s.get_publisher_count() >= 1 for s in col.subscriptions), timeout=15)
            assert drv.reset_client.wait_for_service(timeout_sec=10)
            beliefs: list[Any] = []
            latencies: list[float] = []
            hops: list[float] = []              # last view published -> belief received (one fusion hop)
            tick_walls: dict[int, float] = {}
            names = drv.scen.view_names
            belief_topic = drv.scen.topics.belief

            episode = [0]

            def do_tick(k: int, views: list[str], start: int | None = None, bad: bool = False,
                        first: tuple[str, ...] = ()) -> Any:
                t = drv.scen.stamp_ns(k)
                n_before = col.counts()[belief_topic]
                t0 = time.monotonic()
                drv.clock.publish(Clock(clock=adapters.ns_to_stamp(t)))
                if start is not None:
                    drv.episode.publish(adapters.episode_to_msg(adapters.EpisodeEvent("start", start, t)))
                    episode[0] = start
                time.sleep(0.02)                # the clock (and the start) reach the node before the views
                if bad:                         # a malformed message: counted, never fused
                    drv.sensors["angles"].publish(JointState(position=[0.0] * 4, header=Header(
                        stamp=adapters.ns_to_stamp(t))))
                if first:                       # a resumed view is not waited for: make sure it is in time
                    drv.publish_views(t, list(first))
                    time.sleep(0.02)
                drv.publish_views(t, [n for n in views if n not in first])
                t_last_view = time.monotonic()
                assert col.wait_for({belief_topic: n_before + 1}, timeout=5), f"no belief for tick {k}"
                msg = col.messages[belief_topic][n_before]
                latencies.append(col.receive_times[belief_topic][n_before] - t0)
                hops.append(col.receive_times[belief_topic][n_before] - t_last_view)
                tick_walls[k] = latencies[-1]
                assert _stamp_ns(msg) == t
                mean, var, present = drv.expected(t)
                b = adapters.belief_from_msg(msg, LATENT, names)
                np.testing.assert_array_equal(b.mean, mean)
                np.testing.assert_allclose(b.variance, var, rtol=1e-12)
                assert b.fused.tolist() == present, (k, b.fused, present)     # the views fused at this tick
                assert (b.tick, b.episode, b.frame_id) == (n_before, episode[0], drv.scen.name)
                a = drv.rng.uniform(-1, 1, 4).astype(np.float32)
                drv.action.publish(adapters.action_to_msg(a, t))
                drv.prev = a
                time.sleep(0.003)               # the action reaches the node before the next clock tick
                beliefs.append((k, present))
                return msg

            k = 0
            drv.ref.reset()
            for _ in range(12):                 # phase A: every view, one malformed angles message
                do_tick(k, names, start=0 if k == 0 else None, bad=(k == 5))
                k += 1
            for _ in range(15):                 # phase B: lidar stopped
                do_tick(k, names[:-1])
                k += 1
            assert not beliefs[-1][1][-1], "lidar should be masked while stopped"
            time.sleep(0.15)
            diag_b = col.messages[drv.scen.topics.diagnostics][-1]
            lidar = _view_status(diag_b, "lidar")
            assert lidar.level in (b"\x01", b"\x03"), lidar
            kv = _kv(lidar)
            assert int(kv["missing_ticks"]) >= 14 and kv["present"] == "false"
            # one wait_s at the first tick with lidar missing, not at every tick: the node's own count of
            # ticks fused after wait_s (phases A and B; was a wall-clock check of each tick's latency)
            assert kv["wait_timeouts"] == "1", kv
            assert _view_status(diag_b, "angles").level != b"\x03"
            resumed_at = k
            for i in range(25):                 # phase C: lidar back
                do_tick(k, names, first=("lidar",) if i == 0 else ())
                k += 1
            assert all(p[-1] for _, p in beliefs[resumed_at:])
            n_diag = col.counts()[drv.scen.topics.diagnostics]
            assert col.wait_for({drv.scen.topics.diagnostics: n_diag + 1}, timeout=2)
            diag_c = col.messages[drv.scen.topics.diagnostics][-1]
            lidar = _view_status(diag_c, "lidar")
            assert lidar.level == b"\x00", (lidar.message, _kv(lidar))
            assert _kv(lidar)["missing_ticks"] == kv["missing_ticks"]
            assert _kv(lidar)["wait_timeouts"] == "1"         # a resumed view is not waited for before it is back
            angles = _kv(_view_status(diag_c, "angles"))
            assert angles["rejected_wrong_length"] == "1"
            assert float(angles["step_latency_p50_us"]) > 0
            assert 5 < float(angles["rate_hz"]) < 2000
            # phase D: ~/reset, then the belief restarts from the N(0, I) prior with a_{t-1} = 0
            fut = drv.reset_client.call_async(Trigger.Request())
            deadline = time.monotonic() + 5
            while not fut.done() and time.monotonic() < deadline:
                spin.spin_once(timeout_sec=0.05)
            assert fut.done() and fut.result().success, "~/reset failed"
            drv.ref.reset()
            drv.prev = np.zeros(4, np.float32)
            for _ in range(5):
                do_tick(k, names)
                k += 1
            # phase E: episode 1 starts (the belief restarts there, a_{t-1} = 0); its ticks carry episode 1
            drv.ref.reset()
            drv.prev = np.zeros(4, np.float32)
            for i in range(4):
                do_tick(k, names, start=1 if i == 0 else None)
                k += 1
            spin.shutdown()
        rc, out = stop_node(proc)
        assert rc == 0, out
        assert "f2c-belief:" in out and "lidar: received" in out
        assert ("EventsExecutor" if executor == "events" else "SingleThreadedExecutor") in out
        # messages serialised in this process (other CDR padding bytes) still take the raw fast path; only the
        # malformed angles message (another length) was deserialised
        for view in ("angular_speeds", "hull_velocity", "contacts", "lidar"):
            assert re.search(rf"{view}: received .*deserialised \(not the raw fast path\) 0\b", out), out
        assert re.search(r"angles: received .*deserialised \(not the raw fast path\) 1\b", out), out
        lat = np.asarray(latencies) * 1e3
        steady = np.asarray([tick_walls[j] for j in tick_walls if tick_walls[j] < wait_s * 0.8]) * 1e3
        print(f"\nbelief graph ({executor}): {k} ticks; test clock publish -> belief received (incl. the 3 ms "
              f"sleep and the 5 view publications) p50 {np.median(steady):.2f} ms, max {lat.max():.1f} ms "
              f"(one wait_s {wait_s} s); "
              f"last view published -> belief received p50 {np.median(hops) * 1e3:.2f} ms, "
              f"p90 {np.percentile(hops, 90) * 1e3:.2f} ms")
        print(out.strip().splitlines()[-7:])
    finally:
        if drv is not None:
            drv.node.destroy_node()
        stop_node(proc)


def test_belief_node_timer_ticks(ctx, checkpoint, tmp_path):
    """tick_source timer without /clock: beliefs at about tick_hz wall rate, stamped with the system time;
    views stamped with the system time are present."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node

    from f2c_msgs.msg import Belief
    from f2c_ros.scenario import load_scenario
    from f2c_ros.wire.qos import qos_profile

    scen = load_scenario(SCENARIO_YAML)
    proc = start_node("f2c_ros.nodes.belief_node", "--ros-args", "-p", f"model:={checkpoint}",
                      "-p", "tick_source:=timer",
                      "-p", "tick_hz:=50.0", "-p", "window_s:=0.2", "-p", "diagnostics_hz:=5.0",
                      log=tmp_path / "belief_timer.log")
    node = None
    try:
        wait_for_output(proc, "running with", timeout=30)
        node = Node("test_free_sensors", context=ctx, start_parameter_services=False)
        pubs = {n: node.create_publisher(_msg_class(s), s.topic, qos_profile(s.qos)) for n, s in scen.sensors.items()}
        topics = {scen.topics.belief: Belief, scen.topics.diagnostics: DiagnosticArray}
        with MessageCollector(ctx, topics) as col:
            assert wait_for_subscribers(list(pubs.values()), timeout=15)
            assert wait_until(lambda: all(s.get_publisher_count() >= 1 for s in col.subscriptions), timeout=15)
            rng = np.random.default_rng(0)
            n0 = col.counts()[scen.topics.belief]
            t_start = time.time_ns()
            sent: set[int] = set()
            end = time.monotonic() + 1.0
            while time.monotonic() < end:                   # free-running sensors at ~100 Hz wall
                now = time.time_ns()
                sent.add(now)
                for name, spec in scen.sensors.items():
                    pubs[name].publish(codec_for(spec).to_msg(rng.normal(size=spec.view.size), now))
                time.sleep(0.01)
            # ~50 beliefs in 1 s on an idle machine; the rate is a benchmark figure, not asserted here (a
            # loaded 2-core CI machine stalls the timer): the timer ticks, each tick stamped with the system
            # time at the tick (increasing, inside this run, never a copied sensor stamp)
            assert col.wait_for({scen.topics.belief: n0 + 2}, timeout=10)
            stamps = [_stamp_ns(m) for m in col.messages[scen.topics.belief][n0:]]
            ticks = [m.tick for m in col.messages[scen.topics.belief][n0:]]
            assert ticks == list(range(ticks[0], ticks[0] + len(ticks)))   # the node's counter, one per tick
            n = len(stamps)
            assert all(b > a for a, b in zip(stamps, stamps[1:])) and stamps[0] >= t_start - NS
            assert stamps[-1] <= time.time_ns() and not set(stamps) & sent
            n_diag = col.counts()[scen.topics.diagnostics]
            assert col.wait_for({scen.topics.diagnostics: n_diag + 1}, timeout=2)
            diag = col.messages[scen.topics.diagnostics][-1]
            ticks_seen = set()
            for name in scen.view_names:
                kv = _kv(_view_status(diag, name))
                # system-time stamps fall inside the window (a broken window gives 0 present ticks; how many
                # depends on publisher stalls, so only that there are some)
                assert int(kv["present_ticks"]) >= 1, (name, kv)
                ticks_seen.add(int(kv["present_ticks"]) + int(kv["missing_ticks"]))
            assert len(ticks_seen) == 1 and ticks_seen.pop() >= n, "every view is counted at every tick"
        rc, out = stop_node(proc)
        assert rc == 0, out
    finally:
        if node is not None:
            node.destroy_node()
        stop_node(proc)


def _load(path: Path) -> MVSSM:
    from f2c_core.checkpoint import load_model

    model, _ = load_model(path)
    return model


def test_policy_node_graph(ctx, tiny_policy, tmp_path):
    """The policy node answers each belief (f2c_msgs/Belief) with an action stamped like the belief
    (deterministic, with the VecNormalize statistics beside the zip)."""
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from stable_baselines3 import PPO

    from f2c_msgs.msg import Belief
    from f2c_ros.scenario import load_scenario
    from f2c_ros.wire import adapters
    from f2c_ros.wire.qos import qos_profile

    scen = load_scenario(SCENARIO_YAML)
    proc = start_node("f2c_ros.nodes.policy_node", "--ros-args", "-p", f"policy:={tiny_policy}",
                      log=tmp_path / "policy.log")
    node = None
    try:
        wait_for_output(proc, "running with", timeout=30)
        node = Node("test_belief_source", context=ctx, start_parameter_services=False)
        pub = node.create_publisher(Belief, scen.topics.belief, qos_profile("reliable"))
        with MessageCollector(ctx, {scen.topics.action: JointState}) as col:
            assert wait_for_subscribers([pub], timeout=15)
            assert wait_until(lambda: col.subscriptions[0].get_publisher_count() >= 1, timeout=15)
            ref = LatentPolicy.load(tiny_policy)
            ppo = PPO.load(str(tiny_policy), device="cpu")
            rng = np.random.default_rng(2)
            sent = []
            for k in range(10):
                mean = rng.normal(size=24).astype(np.float32)
                var = np.exp(rng.normal(size=24))
                t = k * 20_000_000 + 7
                msg = adapters.belief_to_msg(mean, var, t, tick=k, views=scen.view_names,
                                             fused=[True] * len(scen.view_names), frame_id=scen.name)
                pub.publish(msg)
                sent.append((t, mean))
                time.sleep(0.01)
            bad = Belief(mean=[0.0] * 5, variance=[1.0] * 5)          # wrong size: no answer
            pub.publish(bad)
            assert col.wait_for({scen.topics.action: 10}, timeout=10)
            col.wait_quiet(0.3)
            actions = col.messages[scen.topics.action]
            assert len(actions) == 10
            for (t, mean), a in zip(sent, actions):
                assert _stamp_ns(a) == t
                assert list(a.name) == ["hip1", "knee1", "hip2", "knee2"]
                want, _ = ppo.predict(ref.vecnormalize.normalize_obs(mean), deterministic=True)
                np.testing.assert_allclose(np.asarray(a.effort, np.float32), np.clip(want, -1, 1), rtol=0, atol=1e-5)
        rc, out = stop_node(proc)
        assert rc == 0, out
        assert "answered 10 beliefs" in out and "wrong_length" in out
        # raw_belief: the first belief builds the fast decoder, then only the wrong-size one is deserialised
        assert "deserialised (not the raw fast path) 2" in out, out
        print("\n" + out.strip().splitlines()[-1])
    finally:
        if node is not None:
            node.destroy_node()
        stop_node(proc)


def test_fast_policy_forward_equals_sb3_predict(tiny_policy):
    from stable_baselines3 import PPO

    from f2c_ros.latent_policy import LatentPolicy
    lp = LatentPolicy.load(tiny_policy)
    model = PPO.load(str(tiny_policy), device="cpu")
    rng = np.random.default_rng(0)
    for _ in range(50):
        mean = rng.normal(0, 2, lp.obs_dim)
        obs = lp.observation(mean, None)
        if lp.vecnormalize is not None:
            obs = lp.vecnormalize.normalize_obs(obs)
        ref = np.clip(model.predict(obs, deterministic=True)[0], -1, 1)
        np.testing.assert_allclose(lp.act(mean), ref, rtol=0, atol=1e-5)
    assert lp._fast_forward().__qualname__.startswith("_numpy_actor")


@pytest.mark.parametrize("use_variance", [False, True])
def test_lean_act_equals_the_general_path(tmp_path, use_variance):
    """LatentPolicy.act's in-place path (_LeanAct) gives exactly the general path's actions (observation,
    VecNormalize, numpy actor, clip), and leaves bad beliefs to the general path's errors."""
    from f2c_ros.latent_policy import LatentPolicy, PolicyError
    path = _tiny_ppo(tmp_path / "p.zip", obs_dim=48 if use_variance else 24)
    lean, general = LatentPolicy.load(path), LatentPolicy.load(path)
    general._lean_act = lambda latent_dim: None
    rng = np.random.default_rng(1)
    for _ in range(100):
        mean = rng.normal(0, 3, 24).astype(np.float32)
        var = np.exp(rng.normal(0, 2, 24))
        np.testing.assert_array_equal(lean.act(mean, var), general.act(mean, var))
    assert lean._lean is not False and lean._lean is not None
    bad = np.ones(24)
    bad[3] = np.nan
    with pytest.raises(PolicyError, match="NaN"):
        lean.act(bad, np.ones(24))
    if use_variance:
        with pytest.raises(PolicyError, match="> 0"):
            lean.act(np.zeros(24), -np.ones(24))


def test_policy_without_the_numpy_actor_acts_repeatedly(tiny_policy):
    """A policy whose actor is not the numpy one has no lean path and keeps acting through the general one."""
    from f2c_ros.latent_policy import LatentPolicy, _torch_actor
    lp, ref = LatentPolicy.load(tiny_policy), LatentPolicy.load(tiny_policy)
    lp._fast = _torch_actor(lp.model.policy)
    mean = np.random.default_rng(2).normal(0, 2, lp.obs_dim).astype(np.float32)
    for _ in range(3):
        np.testing.assert_allclose(lp.act(mean), ref.act(mean), rtol=0, atol=1e-5)
    assert lp._lean is None


def test_policy_node_raw_belief_rejections(ctx, tiny_policy):
    """raw_belief: garbage bytes are rejected as malformed and NaN means as non_finite (on the fast path),
    never a crash; a canonical belief is answered, the second one without deserialising. (``ctx``: the skip
    outside the private network namespace; the node gets its own context for its parameters.)"""
    import rclpy
    from rclpy.serialization import serialize_message

    from f2c_ros.nodes.policy_node import PolicyNode
    from f2c_ros.wire import adapters

    node = None
    sub_ctx = rclpy.Context()
    rclpy.init(args=["--ros-args", "-p", f"policy:={tiny_policy}"], context=sub_ctx)
    try:
        node = PolicyNode(context=sub_ctx)
        good = bytes(serialize_message(adapters.belief_to_msg(np.zeros(24, np.float32), np.ones(24), 20_000_007)))
        node._on_belief(good)                                        # slow read, builds the decoder
        node._on_belief(good)                                        # fast read
        assert node.answered == 2 and node.slow_reads == 1
        node._on_belief(b"\x00\x01\x00\x00garbage")
        assert node.rejected == {"malformed": 1}
        msg = adapters.belief_to_msg(np.zeros(24, np.float32), np.ones(24), 40_000_007)
        msg.mean[3] = float("nan")
        node._on_belief(bytes(serialize_message(msg)))
        assert node.rejected == {"malformed": 1, "non_finite": 1} and node.answered == 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.shutdown(context=sub_ctx)

"""The simulator node (sim_bridges.bipedal.node) and the sensor node (f2c_ros.nodes.sensor): plain logic, then one
graph test (sim in lockstep + 2 sensor processes + a test-side action responder) that must run inside
``scripts/netns.sh``."""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

from f2c_ros.nodes.sensor import SensorCore
from f2c_ros.scenario import load_scenario
from f2c_ros.wire import adapters as A
from f2c_ros.wire.codecs import codec_for
from sim_bridges.bipedal.env import episode_mask, make_bipedal_env
from sim_bridges.bipedal.node import BipedalSim, SimDriver, tick_messages

SCEN = load_scenario()
TICK_NS = 20_000_000
ZERO = np.zeros(4, np.float32)


def _core(view: str, **kw) -> SensorCore:
    spec_kw = {k: kw.pop(k) for k in ("rate_hz", "noise_std", "dropout", "latency_s") if k in kw}
    spec = replace(SCEN.sensor(view), **spec_kw)
    return SensorCore(spec, SCEN.tick_hz, SCEN.view_index(view), SCEN.view_names, **kw)


def _obs(t: int) -> np.ndarray:
    return np.random.default_rng(t).normal(size=24).astype(np.float32)


# ---------------------------------------------------------------------------------------------- simulator
def test_sim_ticks_stamps_and_reset_seeding():
    sim = BipedalSim(seed=5, episodes=2, max_episode_steps=4)
    ref = gym.make("BipedalWalker-v3", max_episode_steps=4)
    t0 = sim.start()
    assert (t0.tick, t0.stamp_ns, t0.episode, t0.step, t0.start) == (0, 0, 0, 0, True)
    ticks = [t0]
    while (t := sim.step(ZERO)) is not None:
        ticks.append(t)
    assert sim.finished and sim.step(ZERO) is None
    assert [t.tick for t in ticks] == list(range(10))           # 2 episodes x (reset + 4 steps)
    assert [t.stamp_ns for t in ticks] == [k * TICK_NS for k in range(10)]
    assert [t.step for t in ticks] == [0, 1, 2, 3, 4] * 2
    assert [t.episode for t in ticks] == [0] * 5 + [1] * 5
    assert ticks[4].truncated and ticks[4].done and not ticks[3].done
    # the same sequence in gymnasium (note: BipedalWalker's Box2D world is reused across resets, so a trajectory
    # depends on the env's history; an evaluation must reset once per episode with seed + k, as the node does)
    returns = []
    for k in range(2):
        obs, _ = ref.reset(seed=5 + k)                              # episode k: seed + k
        np.testing.assert_array_equal(ticks[5 * k].observation, obs)
        ret = 0.0
        for t in ticks[5 * k + 1: 5 * k + 5]:
            obs, r, *_ = ref.step(ZERO)
            ret += float(r)
            np.testing.assert_array_equal(t.observation, obs)
            assert t.reward == pytest.approx(float(r))
        returns.append(ret)
    assert sim.returns == pytest.approx(returns) and sim.lengths == [4, 4]
    sim.close()


def test_tick_messages_order_and_content():
    sim = BipedalSim(seed=0, episodes=1, max_episode_steps=2)
    first = tick_messages(sim.start())
    assert [role for role, _ in first] == ["clock", "episode", "observation", "reward"]
    start = first[1][1]
    assert isinstance(start, A.get_message_class(A.EPISODE_EVENT))
    assert (start.kind, start.episode, start.steps, A.stamp_to_ns(start.header.stamp)) == (start.START, 0, 0, 0)
    sim.step(ZERO)
    last = sim.step(ZERO)
    msgs = dict(tick_messages(last)[:3])
    roles = [role for role, _ in tick_messages(last)]
    assert roles == ["clock", "observation", "reward", "episode"]
    end = A.episode_from_msg(tick_messages(last)[-1][1])
    assert (end.kind, end.index, end.stamp_ns, end.steps) == ("end", 0, 2 * TICK_NS, 2)   # the episode's length
    assert end.episode_return == last.episode_return
    r = A.reward_from_msg(msgs["reward"])
    assert r.done and r.episode_return == pytest.approx(last.episode_return) and r.stamp_ns == 2 * TICK_NS
    assert A.clock_from_msg(msgs["clock"]) == 2 * TICK_NS
    obs, stamp = A.observation_from_msg(msgs["observation"], 24)
    np.testing.assert_array_equal(obs, last.observation)
    sim.close()


def test_lockstep_driver_waits_for_the_ticks_action():
    sim = BipedalSim(seed=0, episodes=1, max_episode_steps=50)
    d = SimDriver(sim, "lockstep", action_timeout_s=0.5)
    t0 = d.start(now=100.0)
    assert not d.due(100.0) and d.wait_s(100.0) == pytest.approx(0.5)
    a = np.array([0.5, -0.5, 0.5, -0.5], np.float32)
    assert d.on_action(a, t0.stamp_ns + TICK_NS) == "early"
    assert d.on_action(a, t0.stamp_ns) == "accepted"
    assert d.due(100.0)
    t1, timed_out = d.advance(100.01)
    assert t1.tick == 1 and not timed_out
    np.testing.assert_array_equal(d.last_action, a)
    assert d.on_action(ZERO, t0.stamp_ns) == "late"
    assert not d.due(100.3)
    assert d.due(100.52)                                            # timeout: hold the last action
    t2, timed_out = d.advance(100.52)
    assert t2.tick == 2 and timed_out and d.timeouts == 1
    np.testing.assert_array_equal(d.last_action, a)
    assert (d.answered, d.late_actions, d.early_actions) == (1, 1, 1)
    sim.close()


def test_free_driver_steps_on_the_wall_clock_with_the_latest_action():
    sim = BipedalSim(seed=0, episodes=1, max_episode_steps=50)
    d = SimDriver(sim, "free", real_time_factor=2.0)
    d.start(now=0.0)
    assert d.period_s == pytest.approx(0.01)
    assert not d.due(0.005) and d.due(0.0101)
    a = np.full(4, 0.3, np.float32)
    assert d.on_action(a, 123) == "latest"                        # any stamp
    t1, _ = d.advance(0.0101)
    np.testing.assert_array_equal(d.last_action, a)
    assert t1.tick == 1 and not d.due(0.015) and d.due(0.0201)
    sim.close()


# ---------------------------------------------------------------------------------------------- sensor
def test_sensor_extracts_its_view_with_the_ticks_stamp():
    for view in SCEN.view_names:
        core = _core(view)
        for t in range(3):
            (r,) = core.on_observation(_obs(t), t * TICK_NS)
            np.testing.assert_array_equal(r.values, _obs(t)[list(SCEN.sensor(view).view.indices)])
            assert r.stamp_ns == t * TICK_NS
    assert core.on_observation(_obs(2), 2 * TICK_NS) == []       # a duplicate stamp is ignored
    with pytest.raises(A.AdapterError, match="observation has 12 values"):
        core.on_observation(np.zeros(12, np.float32), 9 * TICK_NS)


def _run(core: SensorCore, ticks) -> dict[int, np.ndarray]:
    """stamp -> values of the readings sent (skips left out)."""
    return {r.stamp_ns: r.values for t in ticks for r in core.on_observation(_obs(t), t * TICK_NS)
            if not r.skipped}


def _outcomes(core: SensorCore, ticks) -> list[tuple[int, bool]]:
    """(stamp, skipped) of everything the sensor sends, in order."""
    return [(r.stamp_ns, r.skipped) for t in ticks for r in core.on_observation(_obs(t), t * TICK_NS)]


def test_sensor_noise_and_dropout_are_seeded_per_tick():
    kw = {"noise_std": 0.1, "dropout": 0.3}
    a = _run(_core("lidar", noise_seed=1, **kw), range(400))
    b = _run(_core("lidar", noise_seed=1, **kw), range(400))
    c = _run(_core("lidar", noise_seed=2, **kw), range(400))
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    assert a.keys() != c.keys()
    assert 0.2 < 1 - len(a) / 400 < 0.4                            # dropout rate
    err = np.stack([v - _obs(k // TICK_NS)[14:24] for k, v in a.items()])
    assert abs(err.mean()) < 0.01 and 0.09 < err.std() < 0.11      # Gaussian noise, raw units
    # per-tick seeding: a sensor that missed every other observation agrees on the ticks it saw
    half = _run(_core("lidar", noise_seed=1, **kw), range(0, 400, 2))
    assert half and all(np.array_equal(half[k], a[k]) for k in half if k in a)
    assert set(half) <= set(a)


def test_sensor_announces_every_tick_it_does_not_send():
    """Each observation gives exactly one output, in stamp order: its reading, or a skip when the sensor
    decided to send nothing for that tick (dropout, decimation), released after the same latency."""
    for kw in ({"dropout": 0.4, "noise_seed": 3}, {"rate_hz": 25.0}, {"rate_hz": 10.0, "dropout": 0.3}):
        core = _core("lidar", **kw)
        out = _outcomes(core, range(60))
        assert [s for s, _ in out] == [t * TICK_NS for t in range(60)], kw
        sent = {s for s, skipped in out if not skipped}
        assert sent == set(_run(_core("lidar", **kw), range(60))), kw
        assert 0 < len(sent) < 60, kw
        assert core.counters["skips"] == 60 - len(sent) == core.counters["dropped"] + core.counters["decimated"]
    assert all(not skipped for _, skipped in _outcomes(_core("lidar"), range(10)))    # a perfect sensor
    assert not _core("lidar").can_skip and _core("lidar", dropout=0.1).can_skip
    core = _core("hull_velocity", latency_s=0.03, rate_hz=25.0)  # skips wait for the latency like readings
    sent = []
    for t in range(6):
        sent += [(t, r.stamp_ns // TICK_NS, r.skipped) for r in core.on_clock(t * TICK_NS)]
        sent += [(t, r.stamp_ns // TICK_NS, r.skipped) for r in core.on_observation(_obs(t), t * TICK_NS)]
    assert sent == [(t + 2, t, t % 2 == 1) for t in range(4)]


def test_sensor_decimates_by_sim_time():
    assert sorted(_run(_core("angles", rate_hz=25.0), range(10))) == [t * TICK_NS for t in range(0, 10, 2)]
    assert sorted(_run(_core("angles", rate_hz=10), range(12))) == [0, 5 * TICK_NS, 10 * TICK_NS]
    assert len(_run(_core("angles", rate_hz=50.0), range(10))) == 10


def test_sensor_latency_keeps_stamps_and_order():
    core = _core("hull_velocity", latency_s=0.03)               # 1.5 ticks: sent at the clock of stamp + 2 ticks
    sent: list[tuple[int, int]] = []                             # (clock when sent, stamp)
    for t in range(6):
        now = t * TICK_NS
        sent += [(now, r.stamp_ns) for r in core.on_clock(now)]     # the simulator publishes /clock first
        sent += [(now, r.stamp_ns) for r in core.on_observation(_obs(t), now)]
    assert sent == [((t + 2) * TICK_NS, t * TICK_NS) for t in range(4)]
    assert core.on_clock(7 * TICK_NS)[0].stamp_ns == 4 * TICK_NS    # the clock alone releases too


def _feed_episodes(cores: list[SensorCore], seed: int, episodes: int, T: int
                   ) -> tuple[list[dict[int, set[int]]], list[dict[int, set[int]]]]:
    """Run the simulator (zero actions) through tick_messages -> adapters -> each core; per core: episode ->
    steps at which it sent a message, and episode -> steps at which it announced a skip."""
    sim = BipedalSim(seed=seed, episodes=episodes, max_episode_steps=T)
    sent: list[dict[int, set[int]]] = [{} for _ in cores]
    skipped: list[dict[int, set[int]]] = [{} for _ in cores]
    tick = sim.start()
    while tick is not None:
        for role, msg in tick_messages(tick):
            for i, core in enumerate(cores):
                if role == "episode":
                    out = core.on_episode(A.episode_from_msg(msg))
                elif role == "observation":
                    out = core.on_observation(*A.observation_from_msg(msg))
                else:
                    continue
                for r in out:
                    ep, step = core.episode_of(r.stamp_ns)
                    (skipped if r.skipped else sent)[i].setdefault(ep, set()).add(step)
        tick = sim.step(ZERO)
    sim.close()
    return sent, skipped


@pytest.mark.parametrize("pattern", ["random_k:2", "burst:0.2:3", "fixed:lidar"])
def test_sensor_pattern_masks_equal_missing_views(pattern):
    seed, T, episodes = 7, 20, 4
    env = make_bipedal_env(pattern=pattern, seed=seed, max_episode_steps=T)
    expected = []
    for k in range(episodes):                                    # the gym evaluation the graph run reproduces
        _, info = env.reset(seed=seed + k)
        rows = [info["view_mask"]]
        done = False
        while not done:
            _, _, term, trunc, info = env.step(ZERO)
            rows.append(info["view_mask"])
            done = term or trunc
        expected.append(np.array(rows))
        ref = env.get_wrapper_attr("episode_masks")
        np.testing.assert_array_equal(episode_mask(pattern, seed, k, T, 5, rows=len(rows), view_names=SCEN.view_names),
                                      ref)
    cores = [_core(v, pattern=pattern, pattern_seed=seed, horizon=T) for v in SCEN.view_names]
    sent, skipped = _feed_episodes(cores, seed, episodes, T)
    for i, _ in enumerate(SCEN.view_names):
        for k in range(episodes):
            want = set(np.flatnonzero(expected[k][:, i]).tolist())
            assert sent[i].get(k, set()) == want, (SCEN.view_names[i], k)
            # every other tick of the episode is announced as skipped (the belief need not wait for it)
            assert skipped[i].get(k, set()) == set(range(len(expected[k]))) - want, (SCEN.view_names[i], k)
    assert all(len(e) == T + 1 for e in expected)                # truncated: row T used the mask's second block


def test_sensor_holds_observations_until_their_episode_is_known():
    core = _core("lidar", pattern="random_k:1", pattern_seed=0, horizon=5)
    mask = episode_mask("random_k:1", 0, 0, 5, 5)
    assert core.on_observation(_obs(0), 0) == []                 # the observation overtook "start 0"
    out = core.on_episode(A.EpisodeEvent("start", 0, 0))
    assert [(r.stamp_ns, r.skipped) for r in out] == [(0, not mask[0, 4])]      # the reading, or its skip
    core.on_episode(A.EpisodeEvent("end", 0, 0))                 # a one-tick episode
    assert core.on_observation(_obs(1), TICK_NS) == []           # after "end 0", before "start 1": held
    out = core.on_episode(A.EpisodeEvent("start", 1, TICK_NS))
    m1 = episode_mask("random_k:1", 0, 1, 5, 5)
    assert [(r.stamp_ns, r.skipped) for r in out] == [(TICK_NS, not m1[0, 4])]
    assert core.counters["held"] == 2 and core.counters["unknown_episode"] == 0


def test_sensor_node_reads_raw_observations_like_deserialising():
    """raw_observation (default): the node reads the observation's CDR bytes with the fast decoder after one slow
    read (which builds it), gets what observation_from_msg gets, and rejects garbage bytes as malformed."""
    from tests.ros_helpers import in_private_netns, start_context

    if not in_private_netns():
        pytest.skip("starts rclpy: run inside scripts/netns.sh")
    import rclpy
    from rclpy.serialization import serialize_message

    import f2c_ros.nodes.sensor as sensor_mod

    ctx = start_context()
    node = sensor_mod.SensorNode(context=ctx, view="lidar")
    try:
        codec = node.observation_codec
        assert codec.decodes_raw                         # subscribed raw
        for k in range(1, 6):
            obs = _obs(k)
            data = bytes(serialize_message(A.observation_to_msg(obs, k * TICK_NS)))
            got, stamp = node._read_observation(data)
            np.testing.assert_array_equal(got, obs)
            assert got.dtype == np.float32 and stamp == k * TICK_NS
        assert codec.slow_decodes == 1                   # only the first message was deserialised
        named = A.observation_to_msg(_obs(9), 9 * TICK_NS)
        named.name = [f"j{i}" for i in range(24)]        # another layout: read the slow way, same values
        got, stamp = node._read_observation(bytes(serialize_message(named)))
        np.testing.assert_array_equal(got, _obs(9))
        assert codec.slow_decodes == 2 and stamp == 9 * TICK_NS
        before = node.rejected
        node._on_observation(b"\x00\x01garbage")
        assert node.rejected == before + 1
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)


# ---------------------------------------------------------------------------------------------- graph
def test_graph_lockstep_sim_two_sensors_and_a_responder(tmp_path):
    from tests.ros_helpers import (
        MessageCollector,
        in_private_netns,
        start_context,
        start_node,
        stop_node,
        wait_until,
    )

    if not in_private_netns():
        pytest.skip("ROS graph tests must run in a private network namespace: bash scripts/netns.sh python -m pytest")
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState, LaserScan

    from f2c_ros.wire.qos import qos_profile

    topics = SCEN.topics
    seed, T, pattern = 3, 60, "random_k:2"
    ctx = start_context()
    responder = Node("test_responder", context=ctx, start_parameter_services=False)
    action_pub = responder.create_publisher(JointState, topics.action, qos_profile("reliable"))
    observations: list[tuple[int, np.ndarray]] = []

    def answer(msg: JointState) -> None:
        obs, stamp = A.observation_from_msg(msg, 24)
        observations.append((stamp, obs))
        action_pub.publish(A.action_to_msg(ZERO, stamp))

    responder.create_subscription(JointState, topics.observation, answer, qos_profile("reliable"))
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(responder)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    from geometry_msgs.msg import TwistStamped, Vector3Stamped
    from std_msgs.msg import Header

    from f2c_msgs.msg import EpisodeEvent

    hv, lidar = SCEN.sensor("hull_velocity"), SCEN.sensor("lidar")
    col = MessageCollector(ctx, {hv.topic: TwistStamped, lidar.topic: LaserScan, topics.episode: EpisodeEvent,
                                 topics.reward: Vector3Stamped, topics.skipped: Header},
                           qos=QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))  # matches all
    procs = []
    try:
        col.__enter__()
        t_start = time.monotonic()
        t_start_ns = time.time_ns()
        procs.append(start_node("f2c_ros.nodes.sensor", "--ros-args", "-p", "view:=hull_velocity"))
        procs.append(start_node("f2c_ros.nodes.sensor", "--ros-args", "-p", "view:=lidar", "-p", f"pattern:={pattern}",
                                "-p", f"pattern_seed:={seed}", "-p", f"max_episode_steps:={T}",
                                "-p", f"publish_log:={tmp_path / 'lidar_publish_log.npy'}"))
        assert wait_until(lambda: all(s.get_publisher_count() >= 1 for s in col.subscriptions[:2]), 30), \
            "sensor publishers never appeared"
        sim = start_node("sim_bridges.bipedal.node", "--ros-args", "-p", "episodes:=1", "-p", f"seed:={seed}",
                         "-p", f"max_episode_steps:={T}", "-p", "min_subscribers:=3", "-p", "min_clock_subscribers:=0",
                         "-p", "action_timeout_s:=2.0",
                         "-p", "start_delay_s:=0.5")
        procs.append(sim)
        sim.wait(timeout=60)
        rc, out = stop_node(sim)
        assert rc == 0, out
        assert "f2c-sim: episode 0 return" in out and "timeouts 0" in out, out
        n = len(observations)
        mask = episode_mask(pattern, seed, 0, T, 5, rows=n)[:n, SCEN.view_index("lidar")]
        col.wait_for({hv.topic: n, lidar.topic: int(mask.sum()), topics.skipped: n - int(mask.sum())}, timeout=5)
        col.wait_quiet(0.3, timeout=5)
        for p, sent in zip(procs[:2], (n, int(mask.sum()))):
            rc, sensor_out = stop_node(p)
            assert rc == 0 and f"received {n}," in sensor_out and f"sent {sent}, skips {n - sent}," in sensor_out, \
                sensor_out
        wall = time.monotonic() - t_start
        # the benchmarks' publish log: one (stamp, wall ns) row per lidar message, in publish order
        log = np.load(tmp_path / "lidar_publish_log.npy")
        got = [A.stamp_to_ns(m.header.stamp) for m in col.messages[lidar.topic]]
        assert log.shape == (int(mask.sum()), 2) and sorted(log[:, 0].tolist()) == sorted(got)
        # wall ns of this run (taken after the sensors started, before now), in publish order
        assert (np.diff(log[:, 1]) >= 0).all() and t_start_ns <= log[0, 1] and log[-1, 1] <= time.time_ns()
    finally:
        for p in procs:
            stop_node(p)
        col.close()
        stop.set()
        spinner.join(timeout=5)
        executor.shutdown()
        responder.destroy_node()
        import rclpy

        rclpy.shutdown(context=ctx)

    # every tick's observation was answered, in order, one tick (20 ms of sim time) apart
    stamps = [s for s, _ in observations]
    assert stamps == [k * TICK_NS for k in range(n)] and 2 <= n <= T + 1
    assert f"answered {n}" in out
    # the same episode in-process (lockstep makes the graph run reproducible)
    ref = gym.make("BipedalWalker-v3", max_episode_steps=T)
    np.testing.assert_array_equal(observations[0][1], ref.reset(seed=seed)[0])
    ret = 0.0
    for _, obs in observations[1:]:
        o, r, *_ = ref.step(ZERO)
        ret += float(r)
        np.testing.assert_array_equal(obs, o)
    # sensors: one message per tick with the tick's stamp (lidar: exactly at its unmasked ticks)
    msgs = col.messages
    assert [codec_for(hv).from_msg(m)[1] for m in msgs[hv.topic]] == stamps
    for m, (_, obs) in zip(msgs[hv.topic], observations):
        np.testing.assert_array_equal(codec_for(hv).from_msg(m)[0], obs[[2, 3]])
    assert [codec_for(lidar).from_msg(m)[1] for m in msgs[lidar.topic]] == [s for s, keep in zip(stamps, mask) if keep]
    # ... and a skip announcement (the header its message would have had) at every masked tick; hull_velocity
    # (no pattern, dropout or decimation) never skips
    assert [A.skip_from_msg(m) for m in msgs[topics.skipped]] == [("lidar", s) for s, keep in zip(stamps, mask)
                                                                  if not keep]
    # episode events and rewards: the end message carries the return
    events = [A.episode_from_msg(m) for m in msgs[topics.episode]]
    assert [(e.kind, e.index, e.stamp_ns, e.steps) for e in events] == [("start", 0, 0, 0),
                                                                         ("end", 0, stamps[-1], n - 1)]
    rewards = [A.reward_from_msg(m) for m in msgs[topics.reward]]
    assert [r.stamp_ns for r in rewards] == stamps and rewards[-1].done and not any(r.done for r in rewards[:-1])
    assert events[1].episode_return == pytest.approx(rewards[-1].episode_return) == pytest.approx(ret, abs=1e-4)
    print(f"graph test: {n} ticks, wall {wall:.1f} s")


def test_a_masking_sensor_needs_neither_torch_nor_gymnasium() -> None:
    """A sensor process drawing lockstep masks (f2c_core.missing, numpy only) imports no torch or gymnasium:
    about two seconds of start-up each sensor process no longer pays (bench/bench_sensor_startup.py)."""
    import subprocess
    import sys

    probe = ("import sys\nfrom f2c_ros.scenario import load_scenario\nfrom f2c_ros.nodes.sensor import SensorCore\n"
             "scen = load_scenario()\nspec = scen.sensor('lidar')\n"
             "core = SensorCore(spec, scen.tick_hz, scen.view_index('lidar'), scen.view_names, "
             "pattern='random_k:2', pattern_seed=3)\n"
             "print(sorted(m for m in ('torch', 'gymnasium', 'stable_baselines3') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_lockstep_driver_re_sends_an_unanswered_tick_0_before_holding():
    # discovery is asymmetric: a node the simulator saw may not see it yet and lose tick 0 (SimDriver.resend)
    sim = BipedalSim(seed=0, episodes=1, max_episode_steps=50)
    d = SimDriver(sim, "lockstep", action_timeout_s=0.5, start_resends=2)
    t0 = d.start(now=0.0)
    assert not d.resend(0.2)                                        # not due: the caller does not ask yet
    assert d.due(0.51) and d.resend(0.51) and d.current is t0 and not d.due(0.9)   # re-sent, waits again
    assert d.due(1.02) and d.resend(1.02) and d.resent == 2
    assert d.due(1.53) and not d.resend(1.53)                      # no re-sends left: hold the last action
    t1, timed_out = d.advance(1.53)
    assert t1.tick == 1 and timed_out and d.timeouts == 1
    assert d.due(2.04) and not d.resend(2.04)                      # only the run's first tick is ever re-sent
    d2 = SimDriver(BipedalSim(seed=0, episodes=1, max_episode_steps=50), "lockstep", action_timeout_s=0.5)
    t0 = d2.start(now=0.0)
    assert d2.due(0.6) and d2.resend(0.6)
    assert d2.on_action(ZERO, t0.stamp_ns) == "accepted"            # the copy was answered: step on at once
    assert d2.due(0.61) and not d2.resend(0.61)
    t1, timed_out = d2.advance(0.61)
    assert t1.tick == 1 and not timed_out and (d2.resent, d2.answered) == (1, 1)
    free = SimDriver(BipedalSim(seed=0, episodes=1, max_episode_steps=50), "free")
    free.start(now=0.0)
    assert free.due(1.0) and not free.resend(1.0)
    for s in (sim, d2.sim, free.sim):
        s.close()

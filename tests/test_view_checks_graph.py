"""The graph (f2c launch, lockstep, separate processes): a dropped view's virtual sensor publishes the decoded
reconstruction, per-view information is published every tick, and a stuck sensor is gated and reported faulty.
Runs inside the private network namespace of scripts/netns.sh like every rclpy test."""
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import torch
import yaml

from f2c_core.checkpoint import load_model, save_checkpoint
from f2c_core.fast_step import NumpyBeliefFilter
from f2c_core.faults import parse_fault
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.views import load_views
from f2c_ros.belief_core import BeliefCore
from f2c_ros.launch.plan import DEFAULT_SCENARIO
from f2c_ros.scenario import load_scenario
from f2c_ros.wire import adapters
from f2c_ros.wire.codecs import codec_for

from .ros_helpers import require_private_netns
from .wire_helpers import read_bag_strictly

VIEWS = load_views(DEFAULT_SCENARIO.parent / "bipedal.yaml")
NAMES = [v.name for v in VIEWS]
STEPS = 60
LIDAR = NAMES.index("lidar")


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    import gymnasium as gym
    from stable_baselines3 import PPO

    d = tmp_path_factory.mktemp("models")
    torch.manual_seed(0)
    save_checkpoint(d / "f2c.pt", MVSSM(VIEWS, 4, ModelConfig(hidden_dim=32)), "f2c", {})

    class Latent(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (24,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (4,), np.float32)

        def reset(self, seed=None, options=None):
            return np.zeros(24, np.float32), {}

        def step(self, a):
            return np.zeros(24, np.float32), 0.0, True, False, {}

    PPO("MlpPolicy", Latent(), n_steps=64, batch_size=64, seed=1).save(d / "ppo.zip")
    return d


def _scenario(tmp_path, **belief):
    """A copy of the Bipedal scenario with extra belief settings (paths made absolute)."""
    doc = yaml.safe_load(DEFAULT_SCENARIO.read_text())
    doc["views"] = str((DEFAULT_SCENARIO.parent / doc["views"]).resolve())
    for key in ("model", "policy"):
        doc.pop(key, None)
    doc["belief"] = {**doc.get("belief", {}), **belief}
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def launch(models, tmp_path, scenario, *extra, seed=3):
    require_private_netns()
    cmd = [sys.executable, "-m", "f2c_ros.cli", "launch", str(scenario), "--episodes", "1", "--seed", str(seed),
           "--model", str(models / "f2c.pt"), "--policy", str(models / "ppo.zip"), "--no-monitor",
           "--sim-param", f"max_episode_steps:={STEPS}", "--record", str(tmp_path / "bag"), *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=150, env=os.environ.copy())
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r.stdout


def test_a_dropped_view_is_published_as_its_reconstruction(models, tmp_path):
    scen = _scenario(tmp_path, virtual_views=["lidar", "angles"], view_information=True)
    out = launch(models, tmp_path, scen, "--pattern", "fixed:lidar")
    msgs = read_bag_strictly(tmp_path / "bag")
    s = load_scenario(scen)
    t = s.topics
    model, _ = load_model(models / "f2c.pt", expected_views=s.views)
    beliefs = {b.stamp_ns: b for b in (adapters.belief_from_msg(m.rclpy, 24, NAMES) for m in msgs[t.belief])}
    assert len(beliefs) == STEPS + 1 and all(not b.fused[LIDAR] and b.fused.sum() == 4 for b in beliefs.values())
    assert t.virtual_topic("angles") not in msgs          # angles was fused at every tick: never virtual
    virtual = msgs[t.virtual_topic("lidar")]
    assert len(virtual) == len(beliefs)                   # one reconstruction per tick the lidar was missing
    codec = codec_for(s.sensors["lidar"])
    obs = {}
    for m in msgs[t.observation]:
        x, stamp = adapters.observation_from_msg(m.rclpy)
        obs[stamp] = x
    errors = []
    for m in virtual:
        assert m.msgtype == "sensor_msgs/msg/LaserScan"
        values, stamp = codec.from_msg(m.rclpy)
        with torch.no_grad():
            want = model.reconstruct(torch.as_tensor(beliefs[stamp].mean)[None])["lidar"][0].numpy()
        np.testing.assert_array_equal(values, want.astype(np.float32), err_msg=f"virtual lidar at {stamp}")
        errors.append(float(np.abs(values - obs[stamp][list(s.sensors["lidar"].view.indices)]).mean()))
    print(f"virtual lidar vs the true (unseen) scan: mean abs error {np.mean(errors):.4f} over {len(errors)} ticks "
          "(untrained random model)")
    # per-view information: one ViewState per tick, 0 for the lidar (never fused), >= 0 for the others
    info = msgs[t.information]
    assert len(info) == len(beliefs)
    for m in info:
        assert list(m.rclpy.names) == NAMES
        data = np.asarray(m.rclpy.data)
        assert data[LIDAR] == 0.0 and (data >= 0).all() and data.sum() > 0
    assert re.search(rf"virtual views published: lidar {len(beliefs)}, angles 0", out), out[-2000:]
    # the run plot f2c launch wrote shows it (the information panel reads the same messages)
    from f2c_ros.launch.run_plot import view_information

    stamps, names, data = view_information(tmp_path / "bag", t.information)
    assert names == NAMES and len(stamps) == len(beliefs) and (data[:, LIDAR] == 0).all()
    assert (tmp_path / "bag_run.png").stat().st_size > 10_000


def _consistency_of_lidar(model, fault: str, steps: int = STEPS, seed: int = 3) -> np.ndarray:
    """c_v of the lidar over a zero-action BipedalWalker episode, through BeliefCore in-process."""
    import gymnasium as gym

    env = gym.make("BipedalWalker-v3")
    obs, _ = env.reset(seed=seed)
    core = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, view_information=True)
    core.reset(start_ns=0)
    f = parse_fault(fault)
    c = []
    for k in range(steps):
        t = k * 20_000_000
        for v in VIEWS:
            x = obs[list(v.indices)].astype(np.float32)
            if v.name == "lidar":
                x = f.apply(x)
            core.on_view(v.name, x, t, t, t)
        core.tick(t)
        c.append(core.consistency[LIDAR])
        core.on_action(np.zeros(4, np.float32), t)
        obs, *_ = env.step(np.zeros(4, np.float32))
    return np.array(c[1:])


def test_a_stuck_sensor_is_gated_and_reported_faulty(models, tmp_path):
    model, _ = load_model(models / "f2c.pt", expected_views=VIEWS)
    healthy = _consistency_of_lidar(model, "none")
    stuck = _consistency_of_lidar(model, "stuck:60")
    threshold = 3.0 * float(healthy.max())
    assert stuck.min() > 3 * threshold, (healthy.max(), stuck.min())    # the fault is far beyond the threshold
    scen = _scenario(tmp_path, gate_thresholds={"lidar": threshold}, fault_after_s=0.2)
    out = launch(models, tmp_path, scen, "--sensor-param", "lidar:fault:=stuck:60",
                 "--belief-param", "diagnostics_hz:=50.0")
    msgs = read_bag_strictly(tmp_path / "bag")
    t = load_scenario(scen).topics
    beliefs = sorted((adapters.belief_from_msg(m.rclpy, 24, NAMES) for m in msgs[t.belief]), key=lambda b: b.stamp_ns)
    fused = np.array([b.fused for b in beliefs])
    assert len(fused) == STEPS + 1
    assert fused[0].all()                                 # the first tick has no transition prior to check against
    assert not fused[1:, LIDAR].any()                     # gated at every later tick
    assert fused[:, [i for i in range(len(NAMES)) if i != LIDAR]].all()
    # every stuck scan was on the wire (present), and the belief node said why it was not fused
    lidar = [codec_for(load_scenario(scen).sensors["lidar"]).from_msg(m.rclpy)[0] for m in msgs["/f2c/sensors/lidar"]]
    assert len(lidar) == STEPS + 1 and all((x == 60.0).all() for x in lidar)
    assert re.search(rf"gating: lidar inconsistent {STEPS} \(faulty\)", out), out[-3000:]
    diag = [st for m in msgs[t.diagnostics] for st in m.rclpy.status if st.name.endswith(": lidar")]
    assert diag and diag[-1].level == b"\x02" and "faulty" in diag[-1].message, diag[-1:]


def test_a_late_view_is_refiltered_in_the_graph(models, tmp_path):
    """lidar 2 ticks late (its sensor's latency_s 0.04 s), belief.history_s 0.2: every lidar message reaches the
    belief node after its tick was fused and is re-filtered into it. The belief published at tick k is the filter
    over the bag's views with the lidar present at the ticks whose message had arrived by then (k - 2, or k - 3
    when the late message lost the race against tick k's other views); the bag's training rows (the same rule,
    f2c_ros.bags.bag_dataset) have the lidar at every tick. wait_s 0.5 (not 0.05): on a loaded machine a tick
    fused after 50 ms without an on-time view made that view late too (1 late message each of three views, seen
    under load 6), which is right but not what this test checks; the late lidar costs two waits (LATE_AFTER)."""
    from f2c_ros.bags.bag_dataset import read_ticks

    scen = _scenario(tmp_path, history_s=0.2, wait_s=0.5)
    out = launch(models, tmp_path, scen, "--sensor-param", "lidar:latency_s:=0.04")
    m = re.search(r"re-filtering: (\d+) re-filters, (\d+) steps re-run; late messages (.*)", out)
    assert m, out[-3000:]
    late = dict(x.split() for x in m.group(3).split(", "))
    assert int(late["lidar"]) >= STEPS - 2 and all(int(v) == 0 for k, v in late.items() if k != "lidar"), late
    # one re-filter per tick that found late messages (two may come at once when one lost a race), >= 2 steps each
    assert int(m.group(1)) >= (STEPS - 2) // 2 and int(m.group(2)) >= 2 * int(m.group(1)), m.group(0)
    assert "rejected: late" not in out
    tt = read_ticks(tmp_path / "bag", scen)
    assert tt.masks[:-2, LIDAR].all()                      # re-filtered: every tick whose message came has it
    msgs = read_bag_strictly(tmp_path / "bag")
    s = load_scenario(scen)
    beliefs = {b.stamp_ns: b for b in (adapters.belief_from_msg(x.rclpy, 24, NAMES) for x in msgs[s.topics.belief])}
    model, _ = load_model(models / "f2c.pt", expected_views=s.views)
    actions = {}
    for x in msgs[s.topics.action]:
        a, stamp = adapters.action_from_msg(x.rclpy)
        actions[stamp] = np.clip(a, -1, 1)
    ticks = tt.ticks.tolist()

    def filtered(k: int, lag: int) -> np.ndarray:
        f = NumpyBeliefFilter.from_model(model)
        prev = np.zeros(4, np.float32)
        for j in range(k + 1):
            mask = tt.masks[j].copy()
            mask[LIDAR] = j <= k - lag
            mean, _ = f.step(prev, f.pack({v.name: tt.values[v.name][j] for v in s.views})[0], mask)
            prev = actions[ticks[j]]
        return np.array(mean)

    lags = []
    for k in range(len(ticks)):
        b = beliefs[ticks[k]].mean
        assert not beliefs[ticks[k]].fused[LIDAR]          # the tick itself never had its lidar yet
        lag = next((lag for lag in (2, 3) if np.allclose(b, filtered(k, lag), atol=1e-5)), None)
        assert lag is not None, f"tick {k}: the belief is neither lag 2 nor 3's"
        lags.append(lag)
    print(f"re-filtered beliefs: lag 2 at {lags.count(2)} ticks, lag 3 at {lags.count(3)} of {len(lags)}")

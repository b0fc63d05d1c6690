"""The SUMO graph in separate processes (issue 13: f2c launch config/sumo_ros.yaml; the SUMO simulator node, one
sensor process per junction, the belief node feeding the model one-hot phases, the policy acting with integer
phases): a lockstep run with a missing-view pattern gives the in-process evaluation's return with the pattern's
masks and every recorded message reads strictly; killing one junction's sensor in a free-running run leaves the
belief publishing every tick with that junction masked; a recorded run's bag is the dataset that in-process
collection (sim_bridges.record) with the same seeds and policy records, array for array, and ``f2c train``
pretrains on it. Runs inside the private network namespace of scripts/netns.sh like every rclpy test. libsumo holds
one simulation per process: the graph's runs in the simulator's process, the in-process evaluation's in this one."""
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import torch

from f2c_core.actions import ActionEncoding
from f2c_core.checkpoint import load_model, save_checkpoint
from f2c_core.config_files import config_path
from f2c_core.missing import episode_mask
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_ros.bags.bag_dataset import load_data, read_ticks, trajectories_from_bag
from f2c_ros.belief_core import make_belief_filter
from f2c_ros.scenario import load_scenario
from f2c_ros.wire import adapters
from sim_bridges.sumo.env import ENV_ID  # noqa: F401  (first: libsumo becomes the traci SUMO-RL imports)

from .ros_helpers import killed_view_disagreement, require_private_netns
from .wire_helpers import assert_messages_canonical, read_bag_strictly

SCENARIO = config_path("sumo_ros.yaml")
SCEN = load_scenario(SCENARIO)
NVEC = [4, 4, 4, 4]


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """Throwaway untrained models: an MV-SSM over the 4 junction views (a_{t-1} = 16 one-hots) and a PPO on the
    84-float belief mean acting in MultiDiscrete([4, 4, 4, 4])."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    d = tmp_path_factory.mktemp("sumo_models")
    torch.manual_seed(0)
    save_checkpoint(d / "f2c.pt", MVSSM(SCEN.views, SCEN.action.dim, ModelConfig(latent_dim=84, hidden_dim=32)),
                    "f2c", {})

    class Latent(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (84,), np.float32)
        action_space = gym.spaces.MultiDiscrete(NVEC)

        def reset(self, seed=None, options=None):
            return np.zeros(84, np.float32), {}

        def step(self, a):
            return np.zeros(84, np.float32), 0.0, True, False, {}

    PPO("MlpPolicy", Latent(), n_steps=64, batch_size=64, seed=1).save(d / "ppo.zip")
    return d


def launch(models, bag, steps, *extra, episodes=1, timeout=120):
    require_private_netns()
    cmd = [sys.executable, "-m", "f2c_ros.cli", "launch", "--scenario", "sumo", "--episodes", str(episodes),
           "--model", str(models / "f2c.pt"), "--policy", str(models / "ppo.zip"),
           "--sim-param", f"max_episode_steps:={steps}", "--record", str(bag), *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=os.environ.copy())
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r.stdout


def gym_episode(models, pattern, seed, steps):
    """The in-process evaluation: (return, view masks bool[ticks, V], actions int[steps, 4])."""
    from stable_baselines3 import PPO

    from sim_bridges.multiview import make_multiview_env

    env = make_multiview_env(SCEN.views_path, pattern, seed, representation=models / "f2c.pt",
                             max_episode_steps=steps)
    policy = PPO.load(models / "ppo.zip")
    try:
        obs, info = env.reset(seed=seed)
        masks, actions, total, done = [info["view_mask"]], [], 0.0, False
        while not done:
            action, _ = policy.predict(obs, deterministic=True)
            obs, r, term, trunc, info = env.step(action)
            masks.append(info["view_mask"])
            actions.append(action)
            total += float(r)
            done = term or trunc
    finally:
        env.close()
    return total, np.array(masks, bool), np.array(actions)


def test_lockstep_graph_reproduces_the_in_process_evaluation(models, tmp_path):
    seed, pattern, steps = 3, "random_k:1", 40
    out = launch(models, tmp_path / "bag", steps, "--seed", str(seed), "--pattern", pattern)
    node_lines = "\n".join(line for line in out.splitlines() if line.startswith(("[belief]", "[policy]", "[sim]")))
    tt = read_ticks(tmp_path / "bag", SCEN)
    expected, gym_masks, gym_actions = gym_episode(models, pattern, seed, steps)
    graph = float(tt.returns[-1])
    print(f"graph return {graph:.6f}, in-process {expected:.6f}")
    assert graph == pytest.approx(expected, rel=1e-12, abs=1e-12), node_lines[-3000:]
    # tick t at t * 5 s of sim time, one episode of steps + 1 ticks, the pattern's masks (one junction missing)
    assert tt.ticks.tolist() == [k * 5_000_000_000 for k in range(steps + 1)]
    np.testing.assert_array_equal(gym_masks, episode_mask(pattern, seed, 0, steps, 4, rows=steps + 1)[:steps + 1])
    np.testing.assert_array_equal(tt.masks, gym_masks, err_msg=node_lines[-3000:])
    assert (tt.masks.sum(1) == 3).all()
    # the policy node's phases on the wire: integers 0-3 as floats, the in-process policy's actions
    assert tt.has_action.all()
    np.testing.assert_array_equal(tt.actions[:-1], gym_actions.astype(np.float32))
    assert len({tuple(a) for a in gym_actions.tolist()}) > 1          # the belief changes the phases
    assert re.search(r"f2c-sim: 1 episodes, .*answered 41, timeouts 0, late 0, early 0, rejected 0", out), out
    b = re.search(r"f2c-belief: (\d+) ticks, \d+ resets, (\d+) wait timeouts", out)
    assert b and (int(b.group(1)), int(b.group(2))) == (steps + 1, 0), node_lines[-3000:]

    # every message reads strictly (rosbags, mcap, rclpy), in the bytes a stock publisher sends
    t = SCEN.topics
    msgs = read_bag_strictly(tmp_path / "bag")
    templated = {t.belief, t.action, *(s.topic for s in SCEN.sensors.values())}
    assert templated | {t.clock, t.observation, t.episode, t.reward, t.diagnostics, t.skipped} <= set(msgs)
    for topic, ms in msgs.items():
        assert ms and assert_messages_canonical(ms, zero_padding=topic in templated) == len(ms)
    for m in msgs[t.action]:
        assert list(m.rclpy.name) == ["1", "2", "5", "6"] and list(m.rosbags.name) == ["1", "2", "5", "6"]
    # each belief is the filter over the bag's views with a_{t-1} = the one-hots of the phases answering t - 1
    model, _ = load_model(models / "f2c.pt", expected_views=SCEN.views)
    filt, enc = make_belief_filter(model), ActionEncoding(nvec=NVEC)
    filt.reset()
    beliefs = [adapters.belief_from_msg(m.rclpy, 84, SCEN.view_names) for m in msgs[t.belief]]
    assert [b.stamp_ns for b in beliefs] == tt.ticks.tolist() and {b.frame_id for b in beliefs} == {"sumo"}
    prev = enc.zeros()
    for i, b in enumerate(beliefs):
        mask = tt.masks[i]
        views = {v.name: (tt.values[v.name][i] if mask[k] else None) for k, v in enumerate(SCEN.views)}
        mean, logvar = filt.step_views(prev, views, mask)
        np.testing.assert_array_equal(b.mean, np.asarray(mean, np.float32), err_msg=f"belief at tick {i}")
        np.testing.assert_array_equal(b.variance, np.exp(np.asarray(logvar, np.float64)))
        np.testing.assert_array_equal(b.fused, mask)
        prev = enc.encode(tt.actions[i].astype(np.int64))


def assert_same_trajectories(got, want, what):
    """Every array of two :class:`Trajectories` equal: views, per-view obs (float32, bit for bit), actions (the
    one-hots), rewards (to float32 precision), episode starts and dones (so the same episode boundaries), masks."""
    assert [v.to_dict() for v in got.views] == [v.to_dict() for v in want.views], what
    assert len(got) == len(want) and got.episodes() == want.episodes(), (what, got.episodes(), want.episodes())
    for v in want.views:
        assert got.obs[v.name].dtype == want.obs[v.name].dtype == np.float32, (what, v.name)
        np.testing.assert_array_equal(got.obs[v.name], want.obs[v.name], err_msg=f"{what}: view {v.name}")
    assert got.actions.dtype == want.actions.dtype == np.float32, what
    np.testing.assert_array_equal(got.actions, want.actions, err_msg=f"{what}: actions")
    np.testing.assert_allclose(got.rewards, want.rewards, rtol=1e-6, atol=1e-6, err_msg=f"{what}: rewards")
    for name in ("episode_starts", "dones", "masks"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=f"{what}: {name}")


@pytest.mark.parametrize("pattern", ["none", "random_k:1"])
def test_a_recorded_bag_is_the_in_process_dataset_and_f2c_trains_on_it(models, tmp_path, pattern, capsys):
    """Issue 13: offline pretraining from a recorded SUMO bag reads the same dataset arrays as in-process collection
    with the same seeds and policy. The graph runs 2 lockstep episodes (the simulator resets episode k with
    seed + k); sim_bridges.record runs the same deterministic latent PPO on the same MV-SSM belief over
    make_multiview_env(config/sumo.yaml, pattern) episodes reset with those seeds and records the raw views, the
    one-hot phases, rewards, starts, dones and masks; the bag's rows (o_t with the action answering tick t and
    the reward published at tick t+1; the terminal tick is no row) are exactly those rows."""
    from stable_baselines3 import PPO

    from sim_bridges.record import record_policy_episodes, sim_episode_seeds

    seed, steps, episodes = 7, 25, 2
    bag = tmp_path / "bag"
    launch(models, bag, steps, "--seed", str(seed), "--pattern", pattern, episodes=episodes)
    from_bag = trajectories_from_bag(bag, SCEN)
    loaded = load_data([bag], SCENARIO)               # the loader of f2c train / f2c evaluate
    policy = PPO.load(models / "ppo.zip")
    in_process = record_policy_episodes(SCEN.views_path, lambda obs: policy.predict(obs, deterministic=True)[0],
                                        sim_episode_seeds(seed, episodes), pattern,
                                        representation=models / "f2c.pt", max_episode_steps=steps)
    print(f"{pattern}: {len(in_process)} rows, episode returns {in_process.episode_returns().tolist()}")
    assert in_process.episodes() == [(0, steps), (steps, 2 * steps)]
    assert in_process.dones.sum() == episodes and in_process.actions.sum(1).tolist() == [4.0] * len(in_process)
    assert len({tuple(a) for a in in_process.actions.tolist()}) > 1 and in_process.rewards.any()
    for ep in range(episodes):                         # the pattern's masks, as the lockstep sensors draw them
        want = episode_mask(pattern, seed, ep, steps, 4, rows=steps + 1)[:steps]
        np.testing.assert_array_equal(in_process.masks[ep * steps:(ep + 1) * steps], want)
    assert (in_process.masks.sum(1) == (4 if pattern == "none" else 3)).all()
    for v in SCEN.views:                               # a missing view holds its fill (zeros), not its value
        k = SCEN.view_index(v.name)
        assert not in_process.obs[v.name][~in_process.masks[:, k]].any()
    assert_same_trajectories(from_bag, in_process, "trajectories_from_bag")
    assert_same_trajectories(loaded, in_process, "load_data")
    if pattern != "none":
        return
    # and f2c train pretrains on the bag (the sumo preset's LSTM MV-SSM, smoke budget): the same weights as
    # pretraining on the in-process dataset saved as .npz
    from f2c_ros.cli import main

    in_process.save(tmp_path / "in_process.npz")
    models_of, losses = {}, {}
    for name, data in (("bag", bag), ("npz", tmp_path / "in_process.npz")):
        capsys.readouterr()
        assert main(["train", "--data", str(data), "--views", str(SCENARIO), "--out", str(tmp_path / name),
                     "--preset", "sumo", "--preset", "smoke", "--no-progress"]) == 0
        if name == "bag":
            out = capsys.readouterr().out
            assert f"[bag] {bag}: {episodes} episodes, {episodes * steps} steps" in out, out
        models_of[name], _ = load_model(tmp_path / name / "best.pt", expected_views=SCEN.views)
        metrics = json.loads((tmp_path / name / "metrics.json").read_text())
        assert metrics["steps"] > 0 and metrics["train_windows"] > 0 and metrics["val_windows"] > 0, metrics
        losses[name] = metrics["history"]["train_loss"]
    assert losses["bag"] == losses["npz"]
    model = models_of["bag"]
    assert model.action_dim == 16 and model.cfg.latent_dim == 84 and model.cfg.transition == "lstm"
    want = models_of["npz"].state_dict()
    for k, w in model.state_dict().items():
        torch.testing.assert_close(w, want[k], rtol=0, atol=0, msg=k)


def test_killing_a_junction_sensor_masks_it_and_the_belief_goes_on(models, tmp_path):
    """Free-running (50 sim s per wall s: a tick every 0.1 s) with the policy hosted in the belief node;
    junction_2's sensor process is stopped at 150 s of sim time (tick 30)."""
    steps, drop_s = 70, 150.0
    out = launch(models, tmp_path / "bag", steps, "--mode", "free", "--sim-param", "real_time_factor:=50",
                 "--fused-policy", "--drop", f"junction_2@{drop_s:g}")
    assert "stopping sensor 'junction_2'" in out, out[-3000:]
    tt = read_ticks(tmp_path / "bag", SCEN)
    t = tt.ticks * 1e-9
    assert len(tt.ticks) == steps + 1
    j2 = tt.masks[:, SCEN.view_index("junction_2")]
    assert j2[t < drop_s].mean() > 0.9                        # present before the drop
    gone = np.flatnonzero(~j2 & (t >= drop_s))
    assert len(gone) >= 20, j2                                # masked after the kill ...
    assert not j2[gone[0]:].any(), j2                          # ... at every tick from then on
    others = np.delete(tt.masks, SCEN.view_index("junction_2"), axis=1)
    assert others[gone[0]:].mean() > 0.9                      # the other junctions carry on
    # the belief node fused every tick (its own count) and published each: the bag has a belief for every tick
    # from the recorder's first one on (free-running, nothing waits for the recorder to subscribe to the belief
    # and action topics, so it may miss the first ticks' messages), with junction_2 not fused once it was gone
    b = re.search(r"f2c-belief: (\d+) ticks", out)
    assert b and int(b.group(1)) == steps + 1, out[-3000:]
    beliefs = [adapters.belief_from_msg(m.rclpy, 84, SCEN.view_names)
               for m in read_bag_strictly(tmp_path / "bag")[SCEN.topics.belief]]
    first = tt.ticks.tolist().index(beliefs[0].stamp_ns)
    assert first < gone[0] and [b.stamp_ns for b in beliefs] == tt.ticks[first:].tolist()
    # junction_2 not fused from the first tick it is gone on, but for the sensor's final message, which the kill
    # can cut off from the recorder or the belief node (the one tick they may disagree at)
    # (looked at from one tick before the drop on: earlier, free-running, a message can miss its tick's window)
    fused_j2 = np.array([b.fused[1] for b in beliefs])
    near = max(first, int(np.flatnonzero(t >= drop_s - 5.0)[0]))
    odd = killed_view_disagreement(j2[near:], fused_j2[near - first:])
    after = gone[0] - first if odd is None else max(gone[0] - first, near - first + odd + 1)
    assert not fused_j2[after:].any()
    assert all(b.fused[[0, 2, 3]].all() for b in beliefs[gone[0] - first:])
    # and the hosted policy answered every tick after it with phases 0-3
    assert tt.has_action[gone[0]:].all()
    assert np.isin(tt.actions[tt.has_action], np.arange(4)).all()
    diag = re.findall(r"junction_2: received (\d+), accepted \d+, missing ticks (\d+)", out)
    assert diag and int(diag[-1][1]) >= len(gone)

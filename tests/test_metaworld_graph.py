"""The Metaworld graph in separate processes (issue 14: f2c launch config/metaworld_ros.yaml; the Metaworld simulator
node publishing each camera's ground-truth frame as sensor_msgs/Image, one camera sensor process per view, the belief
node fusing the three images with an MV-SSM's conv encoders, the policy acting with 4 floats, the recorder).

One lockstep run of 2 short drawer-close episodes with a missing-view pattern (one camera masked per tick) is
launched once for the module; episode 0 gives the in-process evaluation's return, masks and actions, every belief
is the model's filter over the recorded frames, the recorder kept every frame of the 3 ground-truth and the 3 sensor
topics (one per tick, or the pattern's skip), every recorded message reads strictly, and the bag is the in-process
dataset (image views uint8, byte for byte); in episode 1 cam_corner2's sensor process is stopped and the belief goes
on every tick with it masked. Runs inside the private network namespace of scripts/netns.sh like every rclpy test.

The throwaway models: an untrained MV-SSM over the 3 image views (small conv encoders) and an untrained PPO on its
belief mean whose action head is scaled up (so that the belief moves the arm). The in-process side acts with the
policy node's own :class:`f2c_ros.latent_policy.LatentPolicy` of that PPO (its numpy actor; SB3's ``predict`` agrees
to 1e-5, checked), so that both sides apply the same float32 actions and MuJoCo follows the same trajectory."""
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import torch

from f2c_core.checkpoint import load_model, save_checkpoint
from f2c_core.config_files import config_path
from f2c_core.missing import episode_mask
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_ros.bags.bag_dataset import read_ticks, trajectories_from_bag
from f2c_ros.belief_core import TorchBeliefFilter, make_belief_filter
from f2c_ros.scenario import load_scenario
from f2c_ros.wire import adapters
from f2c_ros.wire.codecs import codec_for

from .ros_helpers import killed_view_disagreement, require_private_netns
from .wire_helpers import assert_messages_canonical, read_bag_strictly

SCENARIO = config_path("metaworld_ros.yaml")
SCEN = load_scenario(SCENARIO)
TASK = "drawer-close-v3"
SEED, PATTERN, STEPS = 3, "random_k:1", 24
DROP = "cam_corner2"
DROP_S = 0.35               # sim time: tick 28, step 3 of episode 1 (episode 0 = ticks 0..24, 12.5 ms each)
LATENT = 16
TICK_NS = 12_500_000


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    import gymnasium as gym
    from stable_baselines3 import PPO

    d = tmp_path_factory.mktemp("metaworld_models")
    torch.manual_seed(0)
    cfg = ModelConfig(latent_dim=LATENT, hidden_dim=32, image_channels=8)
    save_checkpoint(d / "f2c.pt", MVSSM(SCEN.views, SCEN.action.dim, cfg), "f2c", {})

    class Latent(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (LATENT,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (4,), np.float32)

        def reset(self, seed=None, options=None):
            return np.zeros(LATENT, np.float32), {}

        def step(self, a):
            return np.zeros(LATENT, np.float32), 0.0, True, False, {}

    ppo = PPO("MlpPolicy", Latent(), n_steps=64, batch_size=64, seed=1)
    with torch.no_grad():                      # SB3 initialises the action head with gain 0.01: ~zero actions
        ppo.policy.action_net.weight.mul_(300.0)
    ppo.save(d / "ppo.zip")
    return d


@pytest.fixture(scope="module")
def run(models, tmp_path_factory):
    """One lockstep graph run, recorded: (launcher stdout, bag)."""
    require_private_netns()
    bag = tmp_path_factory.mktemp("metaworld_run") / "bag"
    cmd = [sys.executable, "-m", "f2c_ros.cli", "launch", "--scenario", "metaworld", "--episodes", "2",
           "--model", str(models / "f2c.pt"), "--policy", str(models / "ppo.zip"), "--seed", str(SEED),
           "--pattern", PATTERN, "--sim-param", f"max_episode_steps:={STEPS}", "--sim-param", f"task:={TASK}",
           "--record", str(bag), "--drop", f"{DROP}@{DROP_S:g}"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240, env=os.environ.copy())
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r.stdout, bag


@pytest.fixture(scope="module")
def strict(run):
    return read_bag_strictly(run[1])


def node_lines(out):
    return "\n".join(line for line in out.splitlines() if line.startswith(("[belief]", "[policy]", "[sim]")))


def gym_episode(models):
    """The in-process evaluation of episode 0 (make_multiview_env with the task, the pattern and the seed, the
    same PPO): (return, view masks bool[ticks, V], actions float32[steps, 4])."""
    from stable_baselines3 import PPO

    from f2c_ros.latent_policy import LatentPolicy
    from sim_bridges.multiview import make_multiview_env

    env = make_multiview_env(SCEN.views_path, PATTERN, SEED, representation=models / "f2c.pt",
                             max_episode_steps=STEPS, env_kwargs={"task": TASK})
    policy, ppo = LatentPolicy.load(models / "ppo.zip"), PPO.load(models / "ppo.zip")
    try:
        obs, info = env.reset(seed=SEED)
        masks, actions, total, done = [info["view_mask"]], [], 0.0, False
        while not done:
            action = policy.act(obs)
            np.testing.assert_allclose(action, ppo.predict(obs, deterministic=True)[0], rtol=0, atol=1e-5)
            obs, r, term, trunc, info = env.step(action)
            masks.append(info["view_mask"])
            actions.append(action)
            total += float(r)
            done = term or trunc
    finally:
        env.close()
    return total, np.array(masks, bool), np.array(actions, np.float32)


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    """The belief node runs torch on one thread (f2c_ros.nodes.belief_node); so does the in-process side."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def test_lockstep_graph_reproduces_the_in_process_evaluation(models, run):
    out, bag = run
    tt = read_ticks(bag, SCEN)
    ep0 = tt.ticks <= STEPS * TICK_NS
    expected, gym_masks, gym_actions = gym_episode(models)
    graph = float(tt.returns[ep0][-1])
    print(f"graph return {graph:.9f}, in-process {expected:.9f}")
    assert graph == expected and expected > 0, node_lines(out)[-3000:]
    # tick t at t / 80 s, 2 episodes of STEPS + 1 ticks; episode 0 with the pattern's masks (one camera missing)
    assert tt.ticks.tolist() == [k * TICK_NS for k in range(2 * (STEPS + 1))]
    np.testing.assert_array_equal(gym_masks, episode_mask(PATTERN, SEED, 0, STEPS, 3, rows=STEPS + 1)[:STEPS + 1])
    np.testing.assert_array_equal(tt.masks[ep0], gym_masks, err_msg=node_lines(out)[-3000:])
    assert (tt.masks[ep0].sum(1) == 2).all()
    assert tt.has_action.all()
    np.testing.assert_array_equal(tt.actions[ep0][:-1], gym_actions)
    assert np.abs(gym_actions).max() > 0.05 and len({tuple(a) for a in gym_actions.tolist()}) > 1
    assert re.search(r"f2c-sim: 2 episodes, .*answered 50, timeouts 0, late 0, early 0, rejected 0", out), out[-3000:]
    b = re.search(r"f2c-belief: (\d+) ticks, \d+ resets, (\d+) wait timeouts, .*step latency p50 (\d+) us max (\d+)",
                  out)
    assert b and int(b.group(1)) == 2 * (STEPS + 1), node_lines(out)[-3000:]
    assert int(b.group(2)) <= 1                       # the dead camera's one wait (episode 1), nothing else
    print(f"belief step latency with 3 images (TorchBeliefFilter, 1 thread): p50 {b.group(3)} us, max {b.group(4)} us")


def test_every_belief_is_the_filter_over_the_recorded_frames(models, run, strict):
    """Each belief (f2c_msgs/Belief) = the model's torch filter (what the belief node runs for image views) over the
    bag's frames present at its tick and a_{t-1} = the action answering the tick before, from N(0, I) at each
    episode start, bit for bit; the fused flags are the bag's presence."""
    tt = read_ticks(run[1], SCEN)
    model, _ = load_model(models / "f2c.pt", expected_views=SCEN.views)
    filt = make_belief_filter(model)
    assert isinstance(filt, TorchBeliefFilter)
    beliefs = [adapters.belief_from_msg(m.rclpy, LATENT, SCEN.view_names) for m in strict[SCEN.topics.belief]]
    assert [b.stamp_ns for b in beliefs] == tt.ticks.tolist() and {b.frame_id for b in beliefs} == {"metaworld"}
    starts = {start for _, start, _ in tt.episodes}
    assert len(starts) == 2
    # the killed camera's final message may have reached the belief node and not the recorder (or the other way):
    # at that one tick the belief's own flag says whether it was fused, and its frame is the simulator's (the
    # sensor sends the ground-truth frame byte for byte: test_the_recorder_keeps_every_frame...)
    k = SCEN.view_index(DROP)
    odd = killed_view_disagreement(tt.masks[:, k], [b.fused[k] for b in beliefs])
    codec = codec_for(SCEN.sensor(DROP))
    truth = {stamp: x for x, stamp in (codec.from_msg(m.rclpy) for m in strict[SCEN.topics.camera_topic(DROP)])}
    prev = np.zeros(4, np.float32)
    for i, b in enumerate(beliefs):
        if int(tt.ticks[i]) in starts:
            filt.reset()
            prev = np.zeros(4, np.float32)
        mask = tt.masks[i].copy()
        views = {v.name: (tt.values[v.name][i] if mask[j] else None) for j, v in enumerate(SCEN.views)}
        if i == odd:
            mask[k] = b.fused[k]
            views[DROP] = truth[int(tt.ticks[i])] if mask[k] else None
        mean, logvar = filt.step_views(prev, views, mask)
        np.testing.assert_array_equal(b.mean, mean, err_msg=f"belief at tick {i}")
        np.testing.assert_array_equal(b.variance, np.exp(np.asarray(logvar, np.float64)))
        np.testing.assert_array_equal(b.fused, mask)
        prev = np.clip(tt.actions[i], -1, 1)


def test_the_recorder_keeps_every_frame_and_every_message_reads_strictly(run, strict):
    """Every recorded message deserialises strictly (rosbags, mcap, rclpy agree) in the bytes a stock publisher sends;
    each ground-truth camera topic has one frame per tick, and each camera sensor topic one per tick its view was
    not masked (the pattern; after the drop, nothing from cam_corner2) while the skipped topic announces the rest:
    every camera message is the simulator's frame of that tick, byte for byte, as sensor_msgs/Image rgb8 84 x 84."""
    out, bag = run
    t = SCEN.topics
    tt = read_ticks(bag, SCEN)
    ticks = tt.ticks.tolist()
    cameras = {t.camera_topic(v) for v in SCEN.view_names}
    sensors = {s.topic for s in SCEN.sensors.values()}
    contract = {t.clock, t.observation, t.episode, t.reward, t.belief, t.action, t.diagnostics, t.skipped}
    assert contract | cameras | sensors <= set(strict), sorted(contract | cameras | sensors - set(strict))
    templated = {t.belief, t.action}
    for topic, ms in strict.items():
        assert ms and assert_messages_canonical(ms, zero_padding=topic in templated) == len(ms), topic
    frames = {}
    for view in SCEN.view_names:
        ms = strict[t.camera_topic(view)]
        codec = codec_for(SCEN.sensor(view))
        assert [adapters.stamp_to_ns(m.rclpy.header.stamp) for m in ms] == ticks, view   # every frame, in order
        for m in ms:
            img = m.rclpy
            assert (img.height, img.width, img.step, img.encoding, img.is_bigendian, img.header.frame_id) == \
                (84, 84, 252, "rgb8", 0, view)
            x, stamp = codec.from_msg(img)
            assert x.dtype == np.uint8 and x.shape == (3, 84, 84)
            assert bytes(img.data) == x.transpose(1, 2, 0).tobytes()
            frames[view, stamp] = x
    skips = [adapters.skip_from_msg(m.rclpy) for m in strict[t.skipped]]
    masks = np.concatenate([episode_mask(PATTERN, SEED, k, STEPS, 3, rows=STEPS + 1)[:STEPS + 1] for k in (0, 1)])
    for k, view in enumerate(SCEN.view_names):
        sent = [adapters.stamp_to_ns(m.rclpy.header.stamp) for m in strict[SCEN.sensor(view).topic]]
        skipped = [s for v, s in skips if v == view]
        for m in strict[SCEN.sensor(view).topic]:
            x, stamp = codec_for(SCEN.sensor(view)).from_msg(m.rclpy)
            np.testing.assert_array_equal(x, frames[view, stamp], err_msg=f"{view} at {stamp}")
        want = [s for s, keep in zip(ticks, masks[:, k]) if keep]
        if view != DROP:
            assert sent == want, view
            assert sorted(sent + skipped) == ticks, view
        else:                                    # alive until the drop: every frame it owed, then nothing
            owed0 = sum(1 for s in want if s <= STEPS * TICK_NS)
            assert sent == want[:len(sent)] and len(sent) >= owed0, (sent, want)
    print("messages per topic:", {topic: len(ms) for topic, ms in sorted(strict.items())})


def test_a_killed_camera_is_masked_and_the_belief_goes_on(run, strict):
    """Episode 1: cam_corner2's sensor process is stopped at 0.35 s of sim time; from then on the belief is published
    every tick with cam_corner2 not fused, the other cameras as the pattern leaves them."""
    out, bag = run
    assert f"stopping sensor '{DROP}'" in out, out[-3000:]
    tt = read_ticks(bag, SCEN)
    k = SCEN.view_index(DROP)
    ep1 = tt.ticks > STEPS * TICK_NS
    gone = np.flatnonzero(ep1 & ~tt.masks[:, k] & (tt.ticks >= DROP_S * 1e9))
    assert len(gone) >= 5, tt.masks[:, k]
    last = np.flatnonzero(tt.masks[:, k])[-1]
    assert not tt.masks[last + 1:, k].any() and tt.ticks[last] < DROP_S * 1e9 + 0.2e9, tt.masks[:, k]
    beliefs = [adapters.belief_from_msg(m.rclpy, LATENT, SCEN.view_names) for m in strict[SCEN.topics.belief]]
    assert [b.stamp_ns for b in beliefs] == tt.ticks.tolist()                    # one belief per tick
    # the belief node and the recorder agree on the camera's messages, but for its final one, which the kill can cut
    # off from one of them: after it, nothing is fused
    odd = killed_view_disagreement(tt.masks[:, k], [b.fused[k] for b in beliefs])
    last = last if odd is None else max(last, odd)
    assert not any(b.fused[k] for b in beliefs[last + 1:])
    others = np.delete(tt.masks[last + 1:], k, axis=1)
    assert (others.sum(1) >= 1).all()                                           # the others carry on
    diag = re.findall(rf"{DROP}: received (\d+), accepted \d+, missing ticks (\d+)", out)
    assert diag and int(diag[-1][1]) >= len(tt.ticks) - 1 - last


def test_the_bag_is_the_in_process_dataset(models, run):
    """Pretraining data: episode 0 of the bag (trajectories_from_bag) = sim_bridges.record's in-process collection
    with the same task, seed, pattern, model and policy, array for array; the image views uint8, byte for byte."""
    from f2c_ros.latent_policy import LatentPolicy
    from sim_bridges.record import record_policy_episodes

    from_bag = trajectories_from_bag(run[1], SCEN).select_episodes([0])
    policy = LatentPolicy.load(models / "ppo.zip")
    in_process = record_policy_episodes(SCEN.views_path, policy.act, [SEED], PATTERN,
                                        representation=models / "f2c.pt", max_episode_steps=STEPS,
                                        env_kwargs={"task": TASK})
    assert len(in_process) == len(from_bag) == STEPS and in_process.episodes() == from_bag.episodes() == [(0, STEPS)]
    for k, v in enumerate(SCEN.views):
        got, want = from_bag.obs[v.name], in_process.obs[v.name]
        assert got.dtype == want.dtype == np.uint8 and got.shape == (STEPS, 3, 84, 84), v.name
        np.testing.assert_array_equal(got, want, err_msg=v.name)
        assert not want[~in_process.masks[:, k]].any() and want[in_process.masks[:, k]].any()   # missing: zeros
    for name in ("actions", "rewards", "episode_starts", "dones", "masks"):
        np.testing.assert_array_equal(getattr(from_bag, name), getattr(in_process, name), err_msg=name)
    assert in_process.rewards.any()

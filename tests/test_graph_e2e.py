"""The whole graph in separate processes (f2c launch): lockstep reproducibility against the in-process gym
evaluation, killing and restarting a sensor process, replay with a topic excluded, pretraining from the bag.
Runs inside the private network namespace of scripts/netns.sh like every rclpy test."""
import os
import re
import subprocess
import sys
from bisect import bisect_right

import numpy as np
import pytest
import torch

from f2c_core.checkpoint import load_model, save_checkpoint
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.views import load_views
from f2c_ros.bags.bag_dataset import read_ticks, trajectories_from_bag
from f2c_ros.belief_core import make_belief_filter
from f2c_ros.launch.plan import DEFAULT_SCENARIO
from f2c_ros.scenario import load_scenario
from f2c_ros.wire import adapters
from f2c_ros.wire.codecs import codec_for
from sim_bridges.bipedal.env import episode_mask

from .ros_helpers import require_private_netns
from .wire_helpers import assert_messages_canonical, read_bag_strictly

VIEWS = load_views(DEFAULT_SCENARIO.parent / "bipedal.yaml")
STEPS = 70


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


def launch(models, tmp_path, *extra, episodes=1, steps=STEPS, timeout=150):
    require_private_netns()
    cmd = [sys.executable, "-m", "f2c_ros.cli", "launch", str(DEFAULT_SCENARIO), "--episodes", str(episodes),
           "--model", str(models / "f2c.pt"), "--policy", str(models / "ppo.zip"),
           "--sim-param", f"max_episode_steps:={steps}", "--record", str(tmp_path / "bag"), *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=os.environ.copy())
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r.stdout


def gym_episode(models, pattern, seed):
    """The in-process gym evaluation: (return, per-tick view masks bool[ticks, V], reset row first)."""
    from stable_baselines3 import PPO

    from sim_bridges.bipedal.env import make_bipedal_env
    env = make_bipedal_env(DEFAULT_SCENARIO.parent / "bipedal.yaml", pattern=pattern, seed=seed,
                           representation=models / "f2c.pt", max_episode_steps=STEPS)
    policy = PPO.load(models / "ppo.zip")
    obs, info = env.reset(seed=seed)
    masks = [info["view_mask"]]
    total, done = 0.0, False
    while not done:
        action, _ = policy.predict(obs, deterministic=True)
        obs, r, term, trunc, info = env.step(action)
        masks.append(info["view_mask"])
        total += float(r)
        done = term or trunc
    return total, np.array(masks, bool)


def assert_the_bag_holds_what_the_nodes_meant(bag, models):
    """Every message of every topic the graph published reads strictly (rosbags' deserialize_cdr, which rejects a
    message with more than 3 bytes past its last field; the mcap ROS 2 decoder; both equal to rclpy's reading),
    its bytes are what a stock publisher sends for it (canonical length, the templated topics' padding zeros),
    and the values are what the publishing node meant: each view = the simulator observation's entries at its
    stamp, each belief (f2c_msgs/Belief) = the model's filter run over the bag's views and actions, with the belief
    node's tick counter, the episode, the scenario's views and which of them were fused (= the bag's presence at
    that tick), each action = the policy acting on that belief, the episode events (f2c_msgs/EpisodeEvent) the
    simulator's start and end with the return and the length. Returns the strict read counts per topic."""
    scen = load_scenario(DEFAULT_SCENARIO)
    t = scen.topics
    msgs = read_bag_strictly(bag)
    templated = {t.belief, t.action, *(s.topic for s in scen.sensors.values())}      # CdrTemplate's bytes
    published = templated | {t.clock, t.observation, t.episode, t.reward, t.diagnostics}
    assert published <= set(msgs), sorted(published - set(msgs))
    for topic, ms in msgs.items():
        assert ms and assert_messages_canonical(ms, zero_padding=topic in templated) == len(ms)

    # views: the observation's entries (no noise, dropout or latency here); a headerless view (none in this
    # scenario: the contacts are a stamped f2c_msgs/ViewState) at the sim time of the last /clock logged before it
    obs = {}
    for m in msgs[t.observation]:
        x, stamp = adapters.observation_from_msg(m.rclpy)
        obs[stamp] = x
    clock = sorted((m.log_ns, adapters.clock_from_msg(m.rclpy)) for m in msgs[t.clock])
    for name, spec in scen.sensors.items():
        idx = list(spec.view.indices)
        for m in msgs[spec.topic]:
            values, stamp = codec_for(spec).from_msg(m.rclpy)
            if stamp is None:
                stamp = clock[bisect_right([c[0] for c in clock], m.log_ns) - 1][1]
            np.testing.assert_array_equal(values, obs[stamp][idx], err_msg=f"{name} at {stamp}")

    # beliefs: the filter over the views present at each tick (the window rule) and a_{t-1}, from N(0, I)
    tt = read_ticks(bag)
    assert len(tt.episodes) == 1
    model, _ = load_model(models / "f2c.pt", expected_views=scen.views)
    filt = make_belief_filter(model)
    filt.reset()
    beliefs = {b.stamp_ns: b for b in (adapters.belief_from_msg(m.rclpy, model.cfg.latent_dim, scen.view_names)
                                        for m in msgs[t.belief])}
    assert [adapters.belief_from_msg(m.rclpy).tick for m in msgs[t.belief]] == list(range(len(beliefs)))
    actions = {}
    for m in msgs[t.action]:
        a, stamp = adapters.action_from_msg(m.rclpy)
        actions[stamp] = a
    assert sorted(beliefs) == tt.ticks.tolist() and sorted(actions) == tt.ticks.tolist()
    prev = np.zeros(scen.sim.action_dim, np.float32)
    for i, tick in enumerate(tt.ticks.tolist()):
        mask = tt.masks[i]
        views = {v.name: (tt.values[v.name][i] if mask[k] else None) for k, v in enumerate(scen.views)}
        mean, logvar = filt.step_views(prev, views, mask)
        b = beliefs[tick]
        np.testing.assert_array_equal(b.mean, np.asarray(mean, np.float32), err_msg=f"belief mean at {tick}")
        np.testing.assert_array_equal(b.variance, np.exp(np.asarray(logvar, np.float64)),
                                      err_msg=f"belief variance at {tick}")
        np.testing.assert_array_equal(b.fused, mask, err_msg=f"views fused at {tick}")
        assert (b.episode, b.frame_id, b.tick) == (0, scen.name, i), tick
        prev = np.clip(actions[tick], -1.0, 1.0)

    # actions: the policy on the belief as sent
    from f2c_ros.latent_policy import LatentPolicy

    policy = LatentPolicy.load(models / "ppo.zip")
    for tick, b in beliefs.items():
        want = policy.act(b.mean, b.variance)
        np.testing.assert_allclose(actions[tick], want, rtol=0, atol=1e-6, err_msg=f"action at {tick}")

    # the episode: its START at the first tick, its END at the last with the return and the episode's length
    events = [adapters.episode_from_msg(m.rclpy) for m in msgs[t.episode]]
    ticks = tt.ticks.tolist()
    assert events == [adapters.EpisodeEvent("start", 0, ticks[0]),
                      adapters.EpisodeEvent("end", 0, ticks[-1], float(tt.returns[-1]), len(ticks) - 1)], events
    return {topic: len(ms) for topic, ms in msgs.items()}


@pytest.mark.parametrize("policy_process", ["separate", "fused"])
def test_lockstep_graph_reproduces_the_gym_evaluation(models, tmp_path, policy_process):
    seed, pattern = 7, "random_k:2"
    extra = ["--fused-policy"] if policy_process == "fused" else []
    out = launch(models, tmp_path, "--seed", str(seed), "--pattern", pattern, *extra)
    m = re.search(r"episode 0 finished: return (-?[\d.]+)", out)
    assert m, out[-2000:]
    tt = read_ticks(tmp_path / "bag")
    graph = float(tt.returns[-1])
    expected, gym_masks = gym_episode(models, pattern, seed)
    print(f"graph return {graph:.4f}, in-process gym {expected:.4f}")
    node_lines = "\n".join(line for line in out.splitlines() if "[belief]" in line or "[policy]" in line)
    assert graph == pytest.approx(expected, abs=1e-3), node_lines[-3000:]   # (late episode starts, timeouts, ...)
    # tick by tick the same views as gym (the pattern's masks for this seed), every tick of the episode
    n = len(gym_masks)
    assert len(tt.ticks) == n, (len(tt.ticks), n)
    np.testing.assert_array_equal(gym_masks, episode_mask(pattern, seed, 0, STEPS, len(VIEWS), rows=n)[:n])
    np.testing.assert_array_equal(tt.masks, gym_masks, err_msg=node_lines[-3000:])
    assert (tt.masks.sum(1) == 3).all()               # exactly 2 of 5 views missing at every tick
    # the sensors announced every tick they skipped (issue 11): the belief node never waited wait_s for them
    b = re.search(r"f2c-belief: (\d+) ticks, \d+ resets, (\d+) wait timeouts", out)
    assert b and int(b.group(1)) == n and int(b.group(2)) == 0, node_lines[-3000:]
    skips = dict(re.findall(r"\[belief\]\s+(\w+): received \d+, accepted \d+, missing ticks \d+, announced skips (\d+)",
                            out))
    assert {k: int(v) for k, v in skips.items()} == {v.name: int(n - gym_masks[:, i].sum())
                                                     for i, v in enumerate(VIEWS)}, node_lines[-3000:]
    # the bytes the nodes published (the action by the policy node, or by the belief node hosting the policy)
    counts = assert_the_bag_holds_what_the_nodes_meant(tmp_path / "bag", models)
    print(f"read strictly: {counts}")


def test_a_simulator_that_starts_before_the_graph_re_sends_tick_0(models, tmp_path):
    # the simulator does not wait for the belief node, the recorder or the sensors and starts at once: whoever had
    # not matched it yet lost tick 0, which it re-sends (same stamps, SimDriver.resend) until answered (the belief
    # node waits first_wait_s for the views of the run's first tick); the episode is still the in-process one, and
    # the bag holds it once (a re-sent copy is not a second start). F2C_TEST_RESENDS=0 shows the failure it fixes.
    seed, pattern = 7, "random_k:2"
    out = launch(models, tmp_path, "--seed", str(seed), "--pattern", pattern, "--fused-policy",
                 "--sim-param", "min_clock_subscribers:=0", "--sim-param", "min_subscribers:=0",
                 "--sim-param", "start_delay_s:=0.0",
                 "--sim-param", "start_resends:=" + os.environ.get("F2C_TEST_RESENDS", "60"))
    resent = re.search(r"f2c-sim: .*tick 0 re-sent (\d+)", out)
    assert resent, out[-3000:]
    print(f"tick 0 re-sent {resent.group(1)} times")
    tt = read_ticks(tmp_path / "bag")
    expected, gym_masks = gym_episode(models, pattern, seed)
    assert float(tt.returns[-1]) == pytest.approx(expected, abs=1e-3), out[-3000:]
    assert len(tt.episodes) == 1 and len(tt.ticks) == len(gym_masks)
    np.testing.assert_array_equal(tt.masks, gym_masks)
    b = re.search(r"f2c-belief: (\d+) ticks, (\d+) resets", out)
    assert b and int(b.group(1)) == len(gym_masks) and int(b.group(2)) == 1, out[-3000:]


def test_killing_and_restarting_a_sensor(models, tmp_path):
    # free-running at real time, so the restarted process (about 1-2 s to come up) rejoins mid-run
    out = launch(models, tmp_path, "--mode", "free", "--drop", "lidar@0.5", "--restore", "lidar@1.0",
                 episodes=4, steps=150)
    assert "stopping sensor 'lidar'" in out and "restarting sensor 'lidar'" in out
    tt = read_ticks(tmp_path / "bag")
    lidar = tt.masks[:, [v.name for v in VIEWS].index("lidar")]
    t = tt.ticks * 1e-9
    assert lidar[(t > 0.1) & (t < 0.45)].all()         # present before the drop
    gone = ~lidar & (t > 0.5)
    assert gone.sum() >= 5                              # masked after the kill
    assert lidar[t > t[gone].max()].any()               # and back after the restart
    ticks_with_belief = np.isin(tt.ticks, tt.belief_stamps)
    assert ticks_with_belief[gone].mean() > 0.9        # the belief kept publishing while lidar was gone
    diag = re.findall(r"lidar: received (\d+), accepted \d+, missing ticks (\d+)", out)
    assert diag and int(diag[-1][1]) >= 5


def test_replay_without_a_topic_masks_it_and_the_bag_trains(models, tmp_path):
    launch(models, tmp_path)
    traj = trajectories_from_bag(tmp_path / "bag")
    assert len(traj) == STEPS, len(traj)              # one episode: every tick but the terminal one
    assert traj.masks.all(), traj.masks.mean(0)        # no pattern, nothing dropped: every view at every tick
    # replay the bag with lidar excluded into a belief node that ticks on the replayed /clock
    require_private_netns()
    belief = subprocess.Popen([sys.executable, "-m", "f2c_ros.nodes.belief_node", "--ros-args", "-p",
                               f"model:={models / 'f2c.pt'}", "-p", "wait_s:=0.02"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        subprocess.run([sys.executable, "-m", "f2c_ros.bags.player", str(tmp_path / "bag"), "--exclude",
                        "/f2c/sensors/lidar", "/f2c/belief", "/diagnostics", "--wait-for-subscribers", "5"],
                       check=True, timeout=60, capture_output=True)
    finally:
        belief.send_signal(2)
        log = belief.communicate(timeout=20)[0]
    m = re.search(r"lidar: received (\d+), accepted \d+, missing ticks (\d+)", log)
    a = re.search(r"angles: received (\d+), accepted (\d+)", log)
    assert m and a, log[-2000:]
    assert int(m.group(1)) == 0 and int(m.group(2)) > 10 and int(a.group(2)) > 10
    from f2c_ros.cli import main
    assert main(["train", "--data", str(tmp_path / "bag"), "--out", str(tmp_path / "run"), "--preset", "smoke",
                 "--no-progress", "--set", "seq_len=4", "--set", "val_fraction=0"]) == 0

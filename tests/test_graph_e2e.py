"""The whole graph in separate processes (f2c launch): lockstep reproducibility against the in-process gym
evaluation, killing and restarting a sensor process, replay with a topic excluded, pretraining from the bag.
Runs inside the private network namespace of scripts/netns.sh like every rclpy test."""
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import torch

from f2c_core.checkpoint import save_checkpoint
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.views import load_views
from f2c_ros.bag_dataset import read_ticks, trajectories_from_bag
from f2c_ros.launch import DEFAULT_SCENARIO

from .ros_helpers import require_private_netns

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


def gym_return(models, pattern, seed):
    from stable_baselines3 import PPO

    from sim_bridges.bipedal_env import make_bipedal_env
    env = make_bipedal_env(DEFAULT_SCENARIO.parent / "bipedal.yaml", pattern=pattern, seed=seed,
                           representation=models / "f2c.pt", max_episode_steps=STEPS)
    policy = PPO.load(models / "ppo.zip")
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        action, _ = policy.predict(obs, deterministic=True)
        obs, r, term, trunc, _ = env.step(action)
        total += float(r)
        done = term or trunc
    return total


@pytest.mark.parametrize("policy_process", ["separate", "fused"])
def test_lockstep_graph_reproduces_the_gym_evaluation(models, tmp_path, policy_process):
    seed, pattern = 7, "random_k:2"
    extra = ["--fused-policy"] if policy_process == "fused" else []
    out = launch(models, tmp_path, "--seed", str(seed), "--pattern", pattern, *extra)
    m = re.search(r"episode 0 finished: return (-?[\d.]+)", out)
    assert m, out[-2000:]
    tt = read_ticks(tmp_path / "bag")
    graph = float(tt.returns[-1])
    expected = gym_return(models, pattern, seed)
    print(f"graph return {graph:.4f}, in-process gym {expected:.4f}")
    node_lines = "\n".join(line for line in out.splitlines() if "[belief]" in line or "[policy]" in line)
    assert graph == pytest.approx(expected, abs=1e-3), node_lines[-3000:]   # (late episode starts, timeouts, ...)
    assert (tt.masks[:-1].sum(1) == 3).all()          # exactly 2 of 5 views missing at every tick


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
    assert traj.masks.all() and len(traj) == STEPS or len(traj) > 10
    # replay the bag with lidar excluded into a belief node that ticks on the replayed /clock
    require_private_netns()
    belief = subprocess.Popen([sys.executable, "-m", "f2c_ros.belief_node", "--ros-args", "-p",
                               f"model:={models / 'f2c.pt'}", "-p", "wait_s:=0.02"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        subprocess.run([sys.executable, "-m", "f2c_ros.player", str(tmp_path / "bag"), "--exclude",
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

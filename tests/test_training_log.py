"""The training-run log (experiments/bipedal/training_log.py): what PPO's envs saw, raw, episode by episode."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from experiments.bipedal.collect import CollectConfig, make_train_env, run
from experiments.bipedal.training_log import list_parts, load_training_log, prune_after, training_logger
from sim_bridges.bipedal.env import load_scenario

torch.set_num_threads(1)
LIMIT = 50


def test_log_replays_in_the_simulator(tmp_path) -> None:
    """The logged env-0 episodes, replayed action by action in a simulator seeded like PPO's env 0, give the
    same raw observations, rewards and episode ends."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    scen = load_scenario()
    seed = 3
    venv = VecNormalize(make_train_env(scen.env_id, 2, seed, LIMIT), gamma=0.999)
    model = PPO("MlpPolicy", venv, n_steps=128, batch_size=64, n_epochs=1, seed=seed, device="cpu")
    cb = training_logger(tmp_path, scen.views, chunk_steps=100, envs=1)
    model.learn(1024, callback=cb)
    traj = load_training_log(tmp_path)
    assert traj is not None and len(list_parts(tmp_path)) >= 2
    assert len(traj.episodes()) >= 10 and traj.dones[-1] and traj.masks.all()
    flat = np.zeros((len(traj), 24), np.float32)
    for v in scen.views:
        flat[:, list(v.indices)] = traj.obs[v.name]
    env = gym.make(scen.env_id, max_episode_steps=LIMIT)
    obs, _ = env.reset(seed=seed)                          # make_vec_env seeds env i with seed + i
    for t in range(len(traj)):
        if traj.episode_starts[t] and t > 0:
            obs, _ = env.reset()
        np.testing.assert_allclose(flat[t], obs, rtol=0, atol=1e-6, err_msg=f"step {t}")
        obs, reward, term, trunc, _ = env.step(traj.actions[t])
        assert abs(traj.rewards[t] - reward) < 1e-5
        assert traj.dones[t] == (term or trunc)
    assert np.abs(traj.actions).max() <= 1.0


def test_collect_puts_the_log_into_the_dataset_and_prunes_on_resume(tmp_path) -> None:
    cfg = CollectConfig(run_dir=tmp_path, timesteps=1024, n_envs=2, checkpoint_every=512, record_checkpoints=1,
                        episodes_per_checkpoint=1, max_episode_steps=LIMIT, ppo_overrides={"n_steps": 256},
                        log_chunk_steps=200, record_noise=0.2, progress=False)
    summary = run(cfg, log=lambda _m: None)
    log_dir = tmp_path / "data" / "training_log"
    logged = load_training_log(log_dir)
    assert logged is not None and 900 <= len(logged) <= 1024          # open episodes at the end are dropped
    assert summary["record"]["training_log_steps"] == len(logged)
    assert summary["record"]["n_steps"] == len(logged) + LIMIT          # + one recorded episode
    parts = list_parts(log_dir)
    removed = prune_after(log_dir, parts[0][0])
    assert [p for _, p in list_parts(log_dir)] == [parts[0][1]] and len(removed) == len(parts) - 1

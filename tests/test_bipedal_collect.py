"""Smoke run of pipeline stage 1 (experiments.bipedal.collect) as a subprocess with tiny budgets: trains,
checkpoints, records a loadable Trajectories npz, resumes training and skips finished work on reruns."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from f2c_core.dataset import Trajectories

ROOT = Path(__file__).resolve().parent.parent
PAPER_VIEWS = [("angles", "real", [0, 4, 6, 9, 11]), ("angular_speeds", "real", [1, 5, 7, 10, 12]),
               ("hull_velocity", "real", [2, 3]), ("contacts", "binary", [8, 13]),
               ("lidar", "real", list(range(14, 24)))]
MAX_STEPS = 40


def _collect(run_dir: Path, timesteps: int, *extra: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "experiments.bipedal.collect", "--run-dir", str(run_dir),
           "--timesteps", str(timesteps), "--n-envs", "1", "--seed", "3", "--checkpoint-every", "512",
           "--ppo", "n_steps=256", "--record-checkpoints", "2", "--episodes-per-checkpoint", "2",
           "--max-episode-steps", str(MAX_STEPS), "--no-log-training", "--no-progress", *extra]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    return subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)


def _ok(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 0, f"collect failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("bipedal_run")


@pytest.fixture(scope="module")
def first_run(run_dir):
    return _ok(_collect(run_dir, 1024))           # (_collect's timeout stops a hang; its duration is not tested)


def test_smoke_run_produces_trajectories(run_dir, first_run):
    out = first_run
    assert "PPO from scratch" in out
    from experiments.bipedal.collect import list_checkpoints

    assert [c.steps for c in list_checkpoints(run_dir / "ppo")] == [0, 512, 1024]
    assert (run_dir / "tb").is_dir() and any((run_dir / "tb").rglob("events.out.tfevents.*"))

    traj = Trajectories.load(run_dir / "data" / "trajectories.npz")
    assert [(v.name, v.kind, list(v.indices)) for v in traj.views] == PAPER_VIEWS
    eps = traj.episodes()
    assert len(eps) == 4                                  # 2 checkpoints x 2 episodes
    assert all(b - a <= MAX_STEPS for a, b in eps)
    assert traj.dones.sum() == 4 and all(traj.dones[b - 1] for _, b in eps)
    assert traj.actions.shape == (len(traj), 4) and np.abs(traj.actions).max() <= 1.0
    assert set(np.unique(traj.obs["contacts"])) <= {0.0, 1.0}
    assert traj.masks.all()

    summary = json.loads((run_dir / "collect_summary.json").read_text())
    assert summary["timesteps"] == 1024
    assert summary["train"]["train_steps_per_s"] > 0
    assert [r["steps"] for r in summary["record"]["checkpoints"]] == [512, 1024]
    assert summary["ppo_hyperparameters"]["n_steps"] == 256 and summary["ppo_hyperparameters"]["gamma"] == 0.999
    for r in summary["record"]["checkpoints"]:
        assert f"checkpoint {r['steps']:>9d} steps" in out and np.isfinite(r["mean_return"])


def test_recorded_views_are_raw_observations(run_dir, first_run):
    """Replaying the recorded actions from the recorded reset seed reproduces the recorded views exactly."""
    from experiments.bipedal.collect import episode_seed

    traj = Trajectories.load(run_dir / "data" / "trajectories.npz")
    manifest = json.loads((run_dir / "data" / "manifest.json").read_text())
    steps = manifest["request"]["checkpoints"][0]
    a, b = traj.episodes()[1]                             # the second episode of the first checkpoint
    env = gym.make("BipedalWalker-v3", max_episode_steps=MAX_STEPS)
    obs, _ = env.reset(seed=episode_seed(3, steps, 1))
    for t in range(a, b):
        for name, _, idx in PAPER_VIEWS:
            np.testing.assert_array_equal(traj.obs[name][t], obs[idx], err_msg=f"{name} at step {t - a}")
        obs, reward, *_ = env.step(traj.actions[t])
        assert reward == pytest.approx(traj.rewards[t], abs=1e-5)


def test_rerun_resumes_then_skips(run_dir, first_run):
    npz = run_dir / "data" / "trajectories.npz"
    out = _ok(_collect(run_dir, 2048))
    assert "resuming from ppo_1024_steps.zip (1024 timesteps) for 1024 more" in out
    summary = json.loads((run_dir / "collect_summary.json").read_text())
    assert summary["timesteps"] == 2048 and summary["train"]["trained_this_run"] == 1024
    assert [r["steps"] for r in summary["record"]["checkpoints"]] == [512, 2048]
    assert "(reused)" in out and "(recorded)" in out      # the 512-step part is reused, the new one recorded
    from stable_baselines3 import PPO

    assert PPO.load(run_dir / "ppo" / "ppo_2048_steps.zip", device="cpu").num_timesteps == 2048

    mtime = npz.stat().st_mtime_ns
    out = _ok(_collect(run_dir, 2048))
    assert "already done" in out and "already complete" in out
    assert npz.stat().st_mtime_ns == mtime
    assert len(Trajectories.load(npz).episodes()) == 4


def test_changed_settings_fail_clearly(run_dir, first_run):
    proc = _collect(run_dir, 4096, "--ppo", "batch_size=32")
    assert proc.returncode != 0 and "different settings" in proc.stderr and "batch_size" in proc.stderr


def test_export_and_load_policy(run_dir, first_run, tmp_path):
    from experiments.bipedal.collect import export_policy, load_policy

    out = export_policy(run_dir, tmp_path / "models" / "bipedal_ppo")
    assert all(p.exists() for p in out.values())
    meta = json.loads(out["json"].read_text())
    assert meta["timesteps"] >= 1024 and meta["run"]["ppo"]["clip_range"] == 0.18
    model, vn = load_policy(out["zip"])
    obs, _ = gym.make("BipedalWalker-v3").reset(seed=0)
    action, _ = model.predict(vn.normalize_obs(obs[None]), deterministic=True)
    assert action.shape == (1, 4)


def test_help_and_bad_flags():
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, "-m", "experiments.bipedal.collect", "--help"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "--episodes-per-checkpoint" in proc.stdout and "resumes" in proc.stdout
    from experiments.bipedal.collect import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["--run-dir", "x", "--ppo", "not_a_key=1"])

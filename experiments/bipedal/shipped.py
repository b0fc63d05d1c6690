"""Ship a trained latent policy into models/ and check the shipped models' returns.

    python -m experiments.bipedal.shipped export --unit runs/bipedal/policy/f2c_k0_s0 --episodes 5
    python -m experiments.bipedal.shipped evaluate            # re-run the recorded seeded evaluation

``export`` copies the unit's latest PPO checkpoint (+ VecNormalize statistics) to
``models/bipedal_latent_ppo.zip`` / ``_vecnormalize.pkl``, and writes ``models/bipedal_latent_ppo.json`` with
the commands that produced it and a seeded evaluation of the shipped pair (``models/bipedal_f2c.pt`` +
policy) at k = 0, 1, 2 views missing per step. ``evaluate`` re-runs that evaluation and compares.
The ROS demo (config/bipedal_ros.yaml) uses exactly these files.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
VIEWS = ROOT / "config" / "bipedal.yaml"
EVAL_SEED = 424242


def evaluate_shipped(models: Path = MODELS, ks: Sequence[int] = (0, 1, 2), episodes: int = 3,
                     seed: int = EVAL_SEED, max_episode_steps: int | None = None) -> dict[str, dict]:
    """Deterministic returns of the shipped F2C MV-SSM + latent policy, ``episodes`` seeded episodes per k."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from sim_bridges.bipedal_env import make_bipedal_env

    torch.set_num_threads(1)
    policy = PPO.load(str(models / "bipedal_latent_ppo.zip"), device="cpu")
    out: dict[str, dict] = {}
    for k in ks:
        env = make_bipedal_env(VIEWS, f"random_k:{k}", seed=seed, representation=models / "bipedal_f2c.pt",
                               max_episode_steps=max_episode_steps)
        vn = VecNormalize.load(str(models / "bipedal_latent_ppo_vecnormalize.pkl"), DummyVecEnv([lambda env=env: env]))
        vn.training, vn.norm_reward = False, False
        returns = []
        for ep in range(episodes):
            obs, _ = env.reset(seed=seed + 1000 * k + ep)
            ret, done = 0.0, False
            while not done:
                action, _ = policy.predict(vn.normalize_obs(np.asarray(obs)[None]), deterministic=True)
                obs, r, term, trunc, _ = env.step(action[0])
                ret += float(r)
                done = bool(term or trunc)
            returns.append(round(ret, 3))
        env.close()
        out[str(k)] = {"returns": returns, "mean": float(np.mean(returns)), "std": float(np.std(returns))}
    return out


def export(unit: Path, episodes: int, models: Path = MODELS) -> dict:
    from experiments.bipedal.policy import latest_policy

    ckpt = latest_policy(unit)
    meta = json.loads((unit / "run.json").read_text())
    shutil.copyfile(ckpt.zip_path, models / "bipedal_latent_ppo.zip")
    shutil.copyfile(ckpt.vecnormalize_path, models / "bipedal_latent_ppo_vecnormalize.pkl")
    t0 = time.perf_counter()
    ev = evaluate_shipped(models, episodes=episodes)
    info = {
        "what": "SB3 PPO on the frozen F2C belief mean (models/bipedal_f2c.pt) for BipedalWalker-v3",
        "unit": str(unit), "timesteps": int(ckpt.steps), "train_missing_views": meta.get("k"),
        "commands": [
            "python -m experiments.bipedal.collect --run-dir runs/bipedal --timesteps 3000000 --n-envs 4",
            "python -m experiments.bipedal.pretrain --run-dir runs/bipedal --methods f2c --seeds 0 --preset fast",
            f"python -m experiments.bipedal.policy --run-dir runs/bipedal --method f2c --k {meta.get('k')} --seed 0",
            f"python -m experiments.bipedal.shipped export --unit {unit} --episodes {episodes}",
        ],
        "evaluation": {"seed": EVAL_SEED, "episodes": episodes, "deterministic": True, "by_k": ev,
                       "seconds": round(time.perf_counter() - t0, 1)},
    }
    (models / "bipedal_latent_ppo.json").write_text(json.dumps(info, indent=1) + "\n")
    return info


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    e = sub.add_parser("export", help="copy a policy unit's latest checkpoint into models/ and evaluate it")
    e.add_argument("--unit", type=Path, required=True, help="RUN/policy/<unit> directory")
    e.add_argument("--episodes", type=int, default=5)
    v = sub.add_parser("evaluate", help="re-run the recorded evaluation of the shipped models")
    v.add_argument("--episodes", type=int, help="default: as recorded")
    args = p.parse_args(argv)
    if args.cmd == "export":
        info = export(args.unit, args.episodes)
        for k, r in info["evaluation"]["by_k"].items():
            print(f"k={k}: mean return {r['mean']:.1f} +- {r['std']:.1f} over {len(r['returns'])} episodes")
        print(f"wrote {MODELS / 'bipedal_latent_ppo.json'}")
        return 0
    recorded = json.loads((MODELS / "bipedal_latent_ppo.json").read_text())["evaluation"]
    n = args.episodes or recorded["episodes"]
    ev = evaluate_shipped(episodes=n)
    for k, r in ev.items():
        rec = recorded["by_k"].get(k, {}).get("mean")
        print(f"k={k}: mean return {r['mean']:.1f} +- {r['std']:.1f} (recorded {rec})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

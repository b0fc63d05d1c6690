"""Stage 1 of the BipedalWalker pipeline (paper appendix D.1, step 1): train a PPO expert on the full
24-float state, then record complete-view trajectories from several of its checkpoints.

    python -m experiments.bipedal.collect --run-dir runs/bipedal --timesteps 3000000 --n-envs 4

Run directory layout (every stage resumes: rerunning the same command finishes what is missing):

    RUN/ppo/ppo_<steps>_steps.zip                    SB3 PPO checkpoints (saved after a PPO update)
    RUN/ppo/ppo_<steps>_steps_vecnormalize.pkl       their VecNormalize statistics
    RUN/ppo/run.json                                 hyperparameters the run was started with
    RUN/tb/ppo_0/                                    TensorBoard logs (rollout/ep_rew_mean, train/...)
    RUN/data/training_log/part_<steps>.npz           every transition of the expert's PPO training run
                                                     (experiments.bipedal.training_log; --no-log-training: none)
    RUN/data/parts/ppo_<steps>_steps.npz (+ .json)   episodes recorded from one checkpoint
    RUN/data/trajectories.npz                        the training log + the recorded episodes, one
                                                     f2c_core.dataset.Trajectories (the pretraining data)
    RUN/data/manifest.json                           which checkpoints/episodes/seeds the npz holds
    RUN/collect_summary.json                         timesteps, wall time, speed, returns per checkpoint

PPO hyperparameters: the RL Baselines3 Zoo entry for BipedalWalker-v3 (``ZOO_PPO`` below, from
DLR-RM/rl-baselines3-zoo ``hyperparams/ppo.yml``), with VecNormalize (obs and reward, gamma = PPO's
gamma, as the zoo does) and SB3's default MlpPolicy (64-64 tanh). The zoo runs 32 envs for 5M steps; the
paper (D.1) trains 3M steps, our default. Training resumes from the latest checkpoint with
``reset_num_timesteps=False`` for the remaining timesteps only (the partial rollout since that checkpoint
and the env states are not restored; the resumed run reseeds its envs with ``seed + steps``).

Trajectories: each recorded step holds the RAW (unnormalised) observation split into the scenario's views
(``config/bipedal.yaml``), the action taken (sampled from the policy, clipped to [-1, 1] as the simulator
applies it; ``--deterministic`` for the mean action), the reward, episode starts and dones. Early, weak
checkpoints are included on purpose so the data covers falls.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from experiments.bipedal.training_log import list_parts, load_training_log, prune_after, training_logger
from experiments.rl_training import (
    Checkpoint,
    Unit,
    list_checkpoints,
    read_json,
    train_unit,
    write_json,
)
from f2c_core.actions import ActionEncoding
from f2c_core.dataset import Trajectories
from f2c_core.errors import run_command
from sim_bridges.bipedal.env import DEFAULT_SCENARIO, BipedalScenario, load_scenario, split_views

ZOO_PPO: dict[str, Any] = {
    "n_steps": 2048,
    "batch_size": 64,
    "gae_lambda": 0.95,
    "gamma": 0.999,
    "n_epochs": 10,
    "ent_coef": 0.0,
    "learning_rate": 3e-4,
    "clip_range": 0.18,
}
"""PPO hyperparameters for BipedalWalker-v3 from the RL Baselines3 Zoo (``hyperparams/ppo.yml``)."""

ZOO_SOURCE = ("DLR-RM/rl-baselines3-zoo hyperparams/ppo.yml, entry BipedalWalker-v3: normalize: true, n_envs: 32, "
              "n_timesteps: 5e6, policy: MlpPolicy, n_steps: 2048, batch_size: 64, gae_lambda: 0.95, gamma: 0.999, "
              "n_epochs: 10, ent_coef: 0.0, learning_rate: 3e-4, clip_range: 0.18 (same at commits 00128b5 and "
              "208b6fd); VecNormalize gamma = PPO gamma as in rl_zoo3's ExperimentManager; other PPO settings are "
              "SB3 defaults")



# ---------------------------------------------------------------------------------------------- config
@dataclass
class CollectConfig:
    """Everything one ``collect`` invocation needs (the CLI flags)."""

    run_dir: Path
    """Run directory (created); all outputs live here."""
    timesteps: int = 3_000_000
    """Total PPO timesteps (paper D.1: 3M). Raising it on a rerun continues training."""
    n_envs: int = 4
    """Parallel envs in one DummyVecEnv (on the 2-core development machine 4 envs in a DummyVecEnv ran
    about 1,900 env steps/s of PPO; SubprocVecEnv was slower)."""
    vec_env: str = "dummy"
    """dummy = SB3 DummyVecEnv (the envs in this process); subproc = SubprocVecEnv (one process per env: needed
    for SUMO with more than one env, libsumo runs one simulation per process)."""
    seed: int = 0
    """Seeds PPO, the training envs and the recording episodes."""
    checkpoint_every: int = 100_000
    """Save a checkpoint at the first PPO update after every multiple of this many timesteps (and at 0)."""
    record_checkpoints: int = 6
    """How many saved checkpoints to record from, evenly spread from the earliest trained one to the last."""
    episodes_per_checkpoint: int = 10
    """Episodes recorded per chosen checkpoint."""
    max_episode_steps: int | None = None
    """Step limit for training and recording envs (default: the registered 1600); small values for smoke runs."""
    deterministic: bool = False
    """Record the policy's mean action instead of sampling (sampling covers more states)."""
    record_noise: float = 0.0
    """Std of Gaussian noise added to every recorded action before clipping (noisy rollouts of the expert)."""
    log_training: bool = True
    """Log every transition of the PPO training run into RUN/data/training_log/ and put it into the dataset."""
    log_chunk_steps: int = 100_000
    """Steps per training-log part (a killed run loses at most the episodes since the last part)."""
    stage: str = "all"
    """all | train | record."""
    ppo_overrides: dict[str, Any] = field(default_factory=dict)
    """Changes to ZOO_PPO (e.g. n_steps for smoke runs); recorded in run.json."""
    threads: int = 1
    """torch intra-op threads."""
    algo: str = "numpy"
    """PPO code (experiments.rl_training.ppo_class): numpy = f2c_core.numpy_ppo.NumpyPPO (SB3's PPO, numpy
    arithmetic, ~7x cheaper updates), sb3 = stable_baselines3.PPO. The checkpoints are SB3's either way."""
    progress: bool = True
    """Show a tqdm progress bar while training."""
    views: Path = DEFAULT_SCENARIO
    """Scenario YAML with the views to record."""
    export: Path | None = None
    """Also export the final policy to this path prefix (PREFIX.zip, PREFIX_vecnormalize.pkl, PREFIX.json)."""

    @property
    def ppo_hyperparameters(self) -> dict[str, Any]:
        return {**ZOO_PPO, **self.ppo_overrides}


# ---------------------------------------------------------------------------------------------- training
VEC_ENVS = ("dummy", "subproc")


def make_train_env(env_id: str, n_envs: int, seed: int, max_episode_steps: int | None, vec_env: str = "dummy"
                   ) -> Any:
    """``n_envs`` Monitor-wrapped copies of the plain (full-state) env in a DummyVecEnv or a SubprocVecEnv."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env must be one of {VEC_ENVS}, got {vec_env!r}")
    env_kwargs: dict[str, Any] = {"render_mode": None}     # no rendering in training (SB3 would ask for rgb_array)
    if max_episode_steps:
        env_kwargs["max_episode_steps"] = int(max_episode_steps)
    cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    kw = {"vec_env_kwargs": {"start_method": "forkserver"}} if cls is SubprocVecEnv else {}
    return make_vec_env(env_id, n_envs=n_envs, seed=seed, vec_env_cls=cls, env_kwargs=env_kwargs, **kw)


def train_expert(cfg: CollectConfig, scen: BipedalScenario, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Train (or continue training) the full-state PPO expert up to ``cfg.timesteps``. Returns a summary."""
    ppo_dir = cfg.run_dir / "ppo"
    hp = cfg.ppo_hyperparameters
    run_meta = {"env": scen.env_id, "n_envs": cfg.n_envs, "seed": cfg.seed, "max_episode_steps": cfg.max_episode_steps,
                "ppo": hp, "vecnormalize": {"norm_obs": True, "norm_reward": True, "gamma": hp["gamma"]},
                "policy": "MlpPolicy", "hyperparameter_source": ZOO_SOURCE}
    if cfg.vec_env != "dummy":
        run_meta["vec_env"] = cfg.vec_env
    ckpts = list_checkpoints(ppo_dir)
    start = ckpts[-1].steps if ckpts else 0
    callbacks = []
    if cfg.log_training and start < cfg.timesteps:
        log_dir = cfg.run_dir / "data" / "training_log"
        removed = prune_after(log_dir, start)
        if removed:
            log(f"[train] training log: removed {len(removed)} part(s) written after {start} timesteps")
        callbacks.append(training_logger(log_dir, scen.views, cfg.log_chunk_steps))
    unit = Unit(unit_dir=ppo_dir, meta=run_meta, timesteps=cfg.timesteps, seed=cfg.seed, ppo=hp, algo=cfg.algo,
                make_venv=lambda s: make_train_env(scen.env_id, cfg.n_envs, cfg.seed + s, cfg.max_episode_steps,
                                                   cfg.vec_env),
                checkpoint_every=cfg.checkpoint_every, tb_dir=cfg.run_dir / "tb", progress=cfg.progress,
                name="PPO", log_prefix="[train]", meta_unchecked=("hyperparameter_source",))
    res = train_unit(unit, log=log, callbacks=callbacks)
    return {"timesteps_target": cfg.timesteps, "resumed_from": start if ckpts else None,
            "timesteps_done": res["timesteps"], "trained_this_run": res["trained_this_run"],
            "train_wall_s": res["wall_s"], "train_steps_per_s": res["steps_per_s"]}


# ---------------------------------------------------------------------------------------------- policies
def load_policy(zip_path: str | Path, vecnormalize_path: str | Path | None = None,
                env_id: str = "BipedalWalker-v3") -> tuple[Any, Any]:
    """(PPO model, frozen VecNormalize) of a checkpoint or an exported policy. The statistics file defaults to
    ``<zip without .zip>_vecnormalize.pkl``. Act with ``model.predict(vn.normalize_obs(raw_obs))``."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    zip_path = Path(zip_path)
    if vecnormalize_path is None:
        vecnormalize_path = zip_path.with_name(zip_path.name.removesuffix(".zip") + "_vecnormalize.pkl")
    for p in (zip_path, Path(vecnormalize_path)):
        if not p.exists():
            raise FileNotFoundError(f"policy file not found: {p}")
    model = PPO.load(str(zip_path), device="cpu")
    vn = VecNormalize.load(str(vecnormalize_path), DummyVecEnv([lambda: gym.make(env_id)]))
    vn.training, vn.norm_reward = False, False
    return model, vn


def export_policy(run_dir: str | Path, dest: str | Path, steps: int | None = None) -> dict[str, Path]:
    """Copy the final (or the ``steps``) checkpoint of a run to ``dest`` for shipping (e.g. models/):
    DEST.zip, DEST_vecnormalize.pkl and DEST.json (provenance: steps, hyperparameters, recorded returns)."""
    run_dir = Path(run_dir)
    ckpts = list_checkpoints(run_dir / "ppo")
    if not ckpts:
        raise FileNotFoundError(f"no PPO checkpoints in {run_dir / 'ppo'}; run the train stage first")
    by_steps = {c.steps: c for c in ckpts}
    if steps is not None and steps not in by_steps:
        raise ValueError(f"no checkpoint at {steps} timesteps; have {sorted(by_steps)}")
    ckpt = by_steps[steps] if steps is not None else ckpts[-1]
    dest = Path(str(dest).removesuffix(".zip"))
    dest.parent.mkdir(parents=True, exist_ok=True)
    out = {"zip": Path(f"{dest}.zip"), "vecnormalize": Path(f"{dest}_vecnormalize.pkl"), "json": Path(f"{dest}.json")}
    shutil.copyfile(ckpt.zip_path, out["zip"])
    shutil.copyfile(ckpt.vecnormalize_path, out["vecnormalize"])
    summary = read_json(run_dir / "collect_summary.json") or {}
    returns = [r for r in summary.get("record", {}).get("checkpoints", []) if r.get("steps") == ckpt.steps]
    write_json(out["json"], {
        "what": "SB3 PPO data-collection policy for BipedalWalker-v3 on the full 24-float state (paper D.1 step 1)",
        "load": "experiments.bipedal.collect.load_policy(zip) -> (model, vecnormalize); "
                "model.predict(vecnormalize.normalize_obs(obs))",
        "timesteps": ckpt.steps,
        "source_checkpoint": str(ckpt.zip_path),
        "run": read_json(run_dir / "ppo" / "run.json"),
        "recorded_returns": returns[0] if returns else None,
        "command": summary.get("command"),
    })
    return out


# ---------------------------------------------------------------------------------------------- recording
def select_checkpoints(ckpts: Sequence[Checkpoint], n: int) -> list[Checkpoint]:
    """``n`` checkpoints evenly spread over the saved ones, the earliest (weakest) and the last included.

    The untrained step-0 policy (mostly stands still or collapses on the spot) counts only when fewer than
    ``n`` trained checkpoints exist (smoke runs)."""
    trained = [c for c in ckpts if c.steps > 0]
    ckpts = trained if len(trained) >= n else list(ckpts)
    if not ckpts:
        return []
    idx = np.unique(np.round(np.linspace(0, len(ckpts) - 1, max(1, min(n, len(ckpts))))).astype(int))
    return [ckpts[i] for i in idx]


def episode_seed(seed: int, steps: int, episode: int, stream: int = 0) -> int:
    """Reset seed of one recorded episode, distinct per (run seed, checkpoint, episode); stream 1 seeds the
    policy's action sampling instead."""
    return int(np.random.SeedSequence([seed, steps, episode, stream]).generate_state(1)[0] % (2**31))


def record_checkpoint(ckpt: Checkpoint, scen: BipedalScenario, episodes: int, seed: int,
                      max_episode_steps: int | None = None, deterministic: bool = False, noise: float = 0.0
                      ) -> tuple[Trajectories, list[float], list[int]]:
    """Run ``episodes`` complete-view episodes of one checkpoint -> (Trajectories, returns, lengths); ``noise``:
    std of Gaussian noise added to each action before clipping (seeded per checkpoint; continuous actions only).
    The actions are stored as the model sees a_{t-1} (:class:`f2c_core.actions.ActionEncoding`: clipped floats,
    or the one-hots of a multi-discrete action)."""
    import gymnasium as gym

    model, vn = load_policy(ckpt.zip_path, ckpt.vecnormalize_path, scen.env_id)
    model.set_random_seed(episode_seed(seed, ckpt.steps, 0, stream=1))
    kwargs = {"max_episode_steps": int(max_episode_steps)} if max_episode_steps else {}
    env = gym.make(scen.env_id, **kwargs)
    enc = ActionEncoding.from_space(env.action_space)
    if noise > 0 and enc.discrete:
        raise ValueError(f"record_noise needs a continuous action; {scen.env_id} has {env.action_space}")
    noise_rng = np.random.default_rng(episode_seed(seed, ckpt.steps, 0, stream=2))
    obs_l: list[np.ndarray] = []
    act_l: list[np.ndarray] = []
    rew_l: list[float] = []
    start_l: list[bool] = []
    done_l: list[bool] = []
    returns: list[float] = []
    lengths: list[int] = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=episode_seed(seed, ckpt.steps, ep))
        ret, n, done = 0.0, 0, False
        while not done:
            norm = np.asarray(vn.normalize_obs(obs[None].astype(np.float64)), dtype=np.float32)
            action, _ = model.predict(norm, deterministic=deterministic)
            action = np.asarray(action)[0]
            if noise > 0:
                action = action + noise * noise_rng.standard_normal(action.shape).astype(np.float32)
            if not enc.discrete:
                action = enc.encode(action)      # clipped as the simulator applies it
            obs_l.append(np.asarray(obs, np.float32))
            act_l.append(enc.encode(action))
            start_l.append(n == 0)
            obs, reward, terminated, truncated, _ = env.step(action)
            done = bool(terminated or truncated)
            rew_l.append(float(reward))
            done_l.append(done)
            ret += float(reward)
            n += 1
        returns.append(ret)
        lengths.append(n)
    env.close()
    vn.venv.close()
    flat = np.stack(obs_l) if obs_l else np.zeros((0, *env.observation_space.shape), np.float32)
    traj = Trajectories(list(scen.views), split_views(flat, scen.views),
                        np.stack(act_l).astype(np.float32) if act_l else np.zeros((0, enc.dim), np.float32),
                        np.asarray(rew_l, np.float32), np.asarray(start_l, bool), np.asarray(done_l, bool))
    return traj, returns, lengths


def _save_traj(traj: Trajectories, path: Path) -> None:
    tmp = path.with_name(".tmp_" + path.name)
    traj.save(tmp)
    os.replace(tmp, path)


def record_dataset(cfg: CollectConfig, scen: BipedalScenario, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Record ``episodes_per_checkpoint`` episodes from each chosen checkpoint into RUN/data/trajectories.npz.

    Skips everything when the manifest says the npz already holds exactly this request; otherwise reuses
    the per-checkpoint parts that match and records only the missing ones."""
    ckpts = select_checkpoints(list_checkpoints(cfg.run_dir / "ppo"), cfg.record_checkpoints)
    if not ckpts:
        raise SystemExit(f"error: no PPO checkpoints in {cfg.run_dir / 'ppo'}; run with --stage train (or all) first")
    data_dir = cfg.run_dir / "data"
    parts_dir = data_dir / "parts"
    parts_dir.mkdir(parents=True, exist_ok=True)
    request = {"checkpoints": [c.steps for c in ckpts], "episodes_per_checkpoint": cfg.episodes_per_checkpoint,
               "seed": cfg.seed, "max_episode_steps": cfg.max_episode_steps, "deterministic": cfg.deterministic,
               "views": [v.to_dict() for v in scen.views]}
    if cfg.record_noise > 0:
        request["record_noise"] = cfg.record_noise
    log_parts = list_parts(data_dir / "training_log") if cfg.log_training else []
    if log_parts:
        request["training_log"] = [p.name for _, p in log_parts]
    out_path = data_dir / "trajectories.npz"
    manifest = read_json(data_dir / "manifest.json")
    if out_path.exists() and manifest is not None and manifest.get("request") == request:
        log(f"[record] already complete: {out_path} ({manifest['n_steps']} steps, {manifest['n_episodes']} episodes)")
        for r in manifest["checkpoints"]:
            log(f"[record]   checkpoint {r['steps']:>9d} steps: mean return {r['mean_return']:8.2f} "
                f"over {r['episodes']} episodes")
        return {**manifest, "skipped": True}

    t0 = time.perf_counter()
    parts: list[Trajectories] = []
    rows: list[dict[str, Any]] = []
    part_request = {k: v for k, v in request.items() if k not in ("checkpoints", "training_log")}
    for c in ckpts:
        part_path = parts_dir / f"{c.name}.npz"
        meta_path = parts_dir / f"{c.name}.json"
        meta = read_json(meta_path)
        if part_path.exists() and meta is not None and meta.get("request") == part_request:
            traj = Trajectories.load(part_path)
            returns, lengths = meta["returns"], meta["lengths"]
            how = "reused"
        else:
            traj, returns, lengths = record_checkpoint(c, scen, cfg.episodes_per_checkpoint, cfg.seed,
                                                       cfg.max_episode_steps, cfg.deterministic, cfg.record_noise)
            _save_traj(traj, part_path)
            write_json(meta_path, {"request": part_request, "steps": c.steps, "returns": returns, "lengths": lengths})
            how = "recorded"
        row = {"steps": c.steps, "episodes": len(returns), "mean_return": float(np.mean(returns)),
               "std_return": float(np.std(returns)), "min_return": float(np.min(returns)),
               "max_return": float(np.max(returns)), "mean_length": float(np.mean(lengths)),
               "falls": int(sum(1 for r in returns if r < -50))}
        rows.append(row)
        parts.append(traj)
        log(f"[record] checkpoint {c.steps:>9d} steps ({how}): mean return {row['mean_return']:8.2f} "
            f"+- {row['std_return']:.2f} over {row['episodes']} episodes, mean length {row['mean_length']:.0f}")
    logged = load_training_log(data_dir / "training_log") if log_parts else None
    if logged is not None:
        log(f"[record] training log: {len(logged)} steps in {len(logged.episodes())} episodes from "
            f"{len(log_parts)} part(s), mean return {float(np.mean(logged.episode_returns())):.1f}")
        parts.insert(0, logged)
    traj = Trajectories.concatenate(parts)
    _save_traj(traj, out_path)
    wall = time.perf_counter() - t0
    manifest = {"request": request, "path": str(out_path), "n_steps": len(traj), "n_episodes": len(traj.episodes()),
                "training_log_steps": len(logged) if logged is not None else 0, "checkpoints": rows,
                "record_wall_s": round(wall, 3)}
    write_json(data_dir / "manifest.json", manifest)
    log(f"[record] wrote {out_path}: {len(traj)} steps, {len(traj.episodes())} episodes in {wall:.1f} s")
    return {**manifest, "skipped": False}


# ---------------------------------------------------------------------------------------------- CLI
def _parse_override(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or key not in ZOO_PPO:
        raise argparse.ArgumentTypeError(f"--ppo expects KEY=VALUE with KEY one of {sorted(ZOO_PPO)}, got {text!r}")
    kind = type(ZOO_PPO[key])
    try:
        return key, kind(float(value)) if kind is int else kind(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--ppo {key}: {value!r} is not a {kind.__name__}") from None


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m experiments.bipedal.collect",
        description="Pipeline stage 1 (paper D.1 step 1): train an SB3 PPO expert on the full BipedalWalker-v3 "
                    "state (RL Zoo hyperparameters, VecNormalize), checkpointing into RUN/ppo, then record "
                    "complete-view trajectories from several checkpoints (weak ones included) into "
                    "RUN/data/trajectories.npz. Rerunning the same command resumes training from the latest "
                    "checkpoint and skips what is already recorded.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--run-dir", type=Path, required=True, help="run directory (created)")
    p.add_argument("--timesteps", type=int, default=3_000_000, help="total PPO timesteps; more on a rerun continues")
    p.add_argument("--n-envs", type=int, default=4, help="envs in the vectorised env")
    p.add_argument("--vec-env", choices=VEC_ENVS, default="dummy",
                   help="dummy: envs in this process; subproc: one process per env (SUMO with --n-envs > 1: "
                        "libsumo runs one simulation per process)")
    p.add_argument("--algo", choices=("numpy", "sb3"), default="numpy",
                   help="PPO code: numpy = f2c_core.numpy_ppo.NumpyPPO (Box actions, ~7x cheaper updates), sb3 = "
                        "stable_baselines3.PPO (any action space, e.g. SUMO's MultiDiscrete phases)")
    p.add_argument("--seed", type=int, default=0, help="seed of PPO, training envs and recorded episodes")
    p.add_argument("--checkpoint-every", type=int, default=100_000,
                   help="checkpoint after the first PPO update past every multiple of this many timesteps")
    p.add_argument("--record-checkpoints", type=int, default=6,
                   help="number of checkpoints to record from, evenly spread from the earliest trained one to the "
                        "last (the untrained step-0 policy only when there are fewer trained ones)")
    p.add_argument("--episodes-per-checkpoint", type=int, default=10, help="episodes recorded per checkpoint")
    p.add_argument("--max-episode-steps", type=int, default=None,
                   help="step limit of training and recording episodes, for smoke runs (None = the env's 1600)")
    p.add_argument("--deterministic", action="store_true", help="record mean actions instead of sampled ones")
    p.add_argument("--record-noise", type=float, default=0.0, metavar="STD",
                   help="std of Gaussian noise added to each recorded action before clipping (noisy rollouts)")
    p.add_argument("--no-log-training", action="store_true",
                   help="do not log the PPO training run's transitions (RUN/data/training_log/) into the dataset")
    p.add_argument("--log-chunk-steps", type=int, default=100_000,
                   help="steps per training-log part (a killed run loses the episodes since the last part)")
    p.add_argument("--stage", choices=("all", "train", "record"), default="all", help="which stage(s) to run")
    p.add_argument("--ppo", type=_parse_override, action="append", default=[], metavar="KEY=VALUE",
                   help=f"override a zoo PPO hyperparameter ({', '.join(f'{k}={v}' for k, v in ZOO_PPO.items())})")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--no-progress", action="store_true", help="no tqdm progress bar")
    p.add_argument("--views", type=Path, default=DEFAULT_SCENARIO, help="scenario YAML with the views")
    p.add_argument("--export", type=Path, default=None, metavar="PREFIX",
                   help="also export the final policy as PREFIX.zip, PREFIX_vecnormalize.pkl, PREFIX.json")
    return p


def config_from_args(args: argparse.Namespace) -> CollectConfig:
    for name in ("timesteps", "n_envs", "checkpoint_every", "record_checkpoints", "episodes_per_checkpoint", "threads",
                 "log_chunk_steps"):
        if getattr(args, name) < 1:
            raise SystemExit(f"error: --{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.max_episode_steps is not None and args.max_episode_steps < 1:
        raise SystemExit("error: --max-episode-steps must be >= 1")
    if args.record_noise < 0:
        raise SystemExit(f"error: --record-noise must be >= 0, got {args.record_noise}")
    return CollectConfig(run_dir=args.run_dir, timesteps=args.timesteps, n_envs=args.n_envs, seed=args.seed,
                         vec_env=args.vec_env, algo=args.algo,
                         checkpoint_every=args.checkpoint_every, record_checkpoints=args.record_checkpoints,
                         episodes_per_checkpoint=args.episodes_per_checkpoint, max_episode_steps=args.max_episode_steps,
                         deterministic=args.deterministic, record_noise=args.record_noise,
                         log_training=not args.no_log_training, log_chunk_steps=args.log_chunk_steps,
                         stage=args.stage, ppo_overrides=dict(args.ppo),
                         threads=args.threads, progress=not args.no_progress, views=args.views, export=args.export)


def run(cfg: CollectConfig, log: Callable[[str], None] = print, argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Run the requested stages and write RUN/collect_summary.json; returns the summary."""
    import torch

    torch.set_num_threads(cfg.threads)
    scen = load_scenario(cfg.views)
    cfg.run_dir.mkdir(parents=True, exist_ok=True)
    summary_path = cfg.run_dir / "collect_summary.json"
    summary: dict[str, Any] = read_json(summary_path) or {}
    t0 = time.perf_counter()
    if cfg.stage in ("all", "train"):
        train = train_expert(cfg, scen, log)
        prev = summary.get("train", {})
        train["train_wall_s_total"] = round(prev.get("train_wall_s_total", 0.0) + train["train_wall_s"], 3)
        summary["train"] = train
    if cfg.stage in ("all", "record"):
        rec = record_dataset(cfg, scen, log)
        rec["request"] = {k: v for k, v in rec["request"].items() if k != "views"}
        summary["record"] = rec
    ckpts = list_checkpoints(cfg.run_dir / "ppo")
    summary.update({
        "env": scen.env_id,
        "timesteps": ckpts[-1].steps if ckpts else 0,
        "checkpoints": [c.steps for c in ckpts],
        "ppo_hyperparameters": cfg.ppo_hyperparameters,
        "hyperparameter_source": ZOO_SOURCE,
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()},
        "command": "python -m experiments.bipedal.collect " + " ".join(argv if argv is not None else sys.argv[1:]),
        "wall_s_last_invocation": round(time.perf_counter() - t0, 3),
    })
    write_json(summary_path, summary)
    if cfg.export is not None:
        out = export_policy(cfg.run_dir, cfg.export)
        log(f"[export] {out['zip']}, {out['vecnormalize']}, {out['json']}")
    log(f"[done] summary: {summary_path}")
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return run_command(parser, lambda: run(config_from_args(args), argv=argv) and 0)


if __name__ == "__main__":
    raise SystemExit(main())

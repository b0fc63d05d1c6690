"""Training one RL policy unit, for every scenario: checkpoints, resume, skip, progress, TensorBoard.

Every policy the project trains is a *unit*: a directory holding its settings (``run.json``), its checkpoints
(``ppo_<steps>_steps.zip`` plus the VecNormalize statistics ``ppo_<steps>_steps_vecnormalize.pkl``) and a
TensorBoard log. :func:`train_unit` trains a unit up to its timesteps, resuming from the latest checkpoint and
skipping a unit that is done; the scenario supplies only the (un-normalised) vectorised env and the settings to
record. Users: the BipedalWalker expert (``experiments.bipedal.collect``, paper D.1 step 1) and the policies on a
frozen representation (``experiments.bipedal.policy``, paper D.1 step 3).

The PPO code is chosen by ``algo`` (:func:`ppo_class`): ``numpy`` (default: :class:`f2c_core.numpy_ppo.NumpyPPO`,
SB3's PPO with its MLP arithmetic in numpy), ``sb3`` (``stable_baselines3.PPO``) or ``sbx`` (sbx-rl, not
installed by default). numpy and sb3 write the same SB3 checkpoint files, so a unit may resume under either.
"""
from __future__ import annotations

import json
import os
import re
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from f2c_core.errors import UserError

CKPT_RE = re.compile(r"^ppo_(\d+)_steps\.zip$")
ALGOS = ("numpy", "sb3", "sbx")


# ---------------------------------------------------------------------------------------------- files
def read_json(path: Path) -> Any:
    return json.loads(path.read_text()) if path.exists() else None


def write_json(path: Path, obj: Any) -> None:
    """Atomic JSON write (a temporary file, then a rename)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2) + "\n")
    os.replace(tmp, path)


@dataclass(frozen=True, order=True)
class Checkpoint:
    """One saved PPO checkpoint: model zip and VecNormalize statistics."""

    steps: int
    zip_path: Path
    vecnormalize_path: Path

    @property
    def name(self) -> str:
        return f"ppo_{self.steps}_steps"


def checkpoint_paths(unit_dir: Path, steps: int) -> Checkpoint:
    return Checkpoint(steps, unit_dir / f"ppo_{steps}_steps.zip", unit_dir / f"ppo_{steps}_steps_vecnormalize.pkl")


def list_checkpoints(unit_dir: str | Path) -> list[Checkpoint]:
    """Complete checkpoints (zip AND VecNormalize statistics present) sorted by timesteps."""
    unit_dir = Path(unit_dir)
    out = []
    if unit_dir.is_dir():
        for p in unit_dir.iterdir():
            m = CKPT_RE.match(p.name)
            if m:
                c = checkpoint_paths(unit_dir, int(m.group(1)))
                if c.vecnormalize_path.exists():
                    out.append(c)
    return sorted(out)


def save_checkpoint(model: Any, unit_dir: Path) -> Checkpoint:
    """Save model + VecNormalize statistics atomically (statistics first: the zip marks completeness)."""
    ckpt = checkpoint_paths(unit_dir, int(model.num_timesteps))
    vn = model.get_vec_normalize_env()
    if vn is None:
        raise RuntimeError("the PPO env has no VecNormalize wrapper")
    tmp_pkl = unit_dir / f".tmp_{ckpt.name}_vecnormalize.pkl"
    vn.save(str(tmp_pkl))
    os.replace(tmp_pkl, ckpt.vecnormalize_path)
    tmp_zip = unit_dir / f".tmp_{ckpt.name}.zip"
    model.save(str(tmp_zip))
    os.replace(tmp_zip, ckpt.zip_path)
    return ckpt


# ---------------------------------------------------------------------------------------------- callbacks
def tqdm_progress(total: int, progress: bool, desc: str) -> Any:
    """An SB3 callback: a tqdm bar over ``total`` timesteps, postfix = mean return of the last 100 episodes."""
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class TqdmProgress(BaseCallback):
        """tqdm bar over all timesteps of the run (SB3's own bar needs rich); postfix = mean episode return."""

        def __init__(self) -> None:
            super().__init__()
            self.bar: Any = None

        def _on_training_start(self) -> None:
            self.bar = tqdm(total=total, initial=self.model.num_timesteps, unit="step", unit_scale=True,
                            dynamic_ncols=True, mininterval=1.0, desc=desc, disable=not progress, file=sys.stderr)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_rollout_end(self) -> None:
            buf = self.model.ep_info_buffer
            if buf:
                self.bar.set_postfix(ep_return=f"{np.mean([e['r'] for e in buf]):.1f}", refresh=False)

        def _on_training_end(self) -> None:
            self.bar.close()

    return TqdmProgress()


def periodic_checkpoint(unit_dir: Path, every: int) -> Any:
    """An SB3 callback: a checkpoint at the first rollout start (i.e. after a PPO update) at or past each multiple
    of ``every`` timesteps after the one training started at."""
    from stable_baselines3.common.callbacks import BaseCallback

    class PeriodicCheckpoint(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next_due = 0
            self.saved: list[int] = []

        def _on_training_start(self) -> None:
            self.next_due = (self.model.num_timesteps // every + 1) * every

        def _on_rollout_start(self) -> None:
            if self.model.num_timesteps >= self.next_due:
                self.saved.append(save_checkpoint(self.model, unit_dir).steps)
                self.next_due = (self.model.num_timesteps // every + 1) * every

        def _on_step(self) -> bool:
            return True

    return PeriodicCheckpoint()


def episodic_return() -> Any:
    """An SB3 callback: ``charts/episodic_return`` / ``charts/episodic_length`` (cleanrl's keys), the mean over the
    episodes that ended since the last log dump (Monitor's raw, unnormalised returns), in SB3's logger."""
    from stable_baselines3.common.callbacks import BaseCallback

    class EpisodicReturn(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                ep = info.get("episode")
                if ep is not None:
                    self.logger.record_mean("charts/episodic_return", float(ep["r"]))
                    self.logger.record_mean("charts/episodic_length", float(ep["l"]))
            return True

    return EpisodicReturn()


# ---------------------------------------------------------------------------------------------- training
def ppo_class(algo: str) -> Any:
    """The PPO class of ``algo``: ``numpy`` = f2c_core.numpy_ppo.NumpyPPO, ``sb3`` = stable_baselines3.PPO,
    ``sbx`` = sbx.PPO (sbx-rl: JAX; ``pip install sbx-rl``)."""
    if algo == "numpy":
        from f2c_core.numpy_ppo import NumpyPPO
        return NumpyPPO
    if algo == "sb3":
        from stable_baselines3 import PPO
        return PPO
    if algo == "sbx":
        try:
            from sbx import PPO as SbxPPO
        except ImportError as exc:
            raise UserError("algo sbx needs sbx-rl, which the project does not install: pip install sbx-rl") from exc
        return SbxPPO
    raise UserError(f"algo must be one of {', '.join(ALGOS)}, got {algo!r}")


@dataclass
class Unit:
    """One RL training unit: what :func:`train_unit` needs, nothing scenario-specific."""

    unit_dir: Path
    """Checkpoints and run.json live here (created)."""
    meta: Mapping[str, Any]
    """Settings recorded in run.json; a rerun must match them (keys in ``meta_unchecked`` excepted)."""
    make_venv: Callable[[int], Any]
    """``make_venv(start)``: the un-normalised VecEnv, seeded for a run starting at ``start`` timesteps."""
    timesteps: int
    """Train up to this many timesteps in all."""
    seed: int
    """PPO seed (a resumed run reseeds with ``seed + start``)."""
    ppo: Mapping[str, Any]
    """PPO keyword arguments (n_steps, batch_size, gamma, ...)."""
    algo: str = "numpy"
    """PPO code, see :func:`ppo_class`."""
    policy_kwargs: Mapping[str, Any] = field(default_factory=dict)
    """SB3 MlpPolicy keyword arguments."""
    normalize_obs: bool = True
    normalize_reward: bool = True
    """VecNormalize settings (reward scaling with gamma = ppo gamma)."""
    checkpoint_every: int = 100_000
    """A checkpoint after the first PPO update past every multiple of this many timesteps (and at 0)."""
    tb_dir: Path | None = None
    """TensorBoard directory (default: unit_dir/tb); runs are logged as ``ppo_1``."""
    progress: bool = True
    """tqdm progress bar."""
    name: str = "PPO"
    """Shown on the progress bar."""
    log_prefix: str = "[PPO]"
    """Starts every log line."""
    meta_unchecked: Sequence[str] = ()
    """run.json keys a rerun may change."""
    init_from: Path | None = None
    """Warm start: an SB3 PPO zip (with ``<stem>_vecnormalize.pkl`` beside it) whose parameters and
    observation statistics a NEW unit starts from (timesteps counted from 0); ignored when resuming."""


def _load_policy(PPO: Any, zip_path: Path, stats: Path, venv: Any, unit: Unit, tb: str) -> tuple[Any, Any]:
    """A saved policy and its VecNormalize statistics on ``venv``, ready to train on (statistics updating)."""
    from stable_baselines3.common.vec_env import VecNormalize

    venv = VecNormalize.load(str(stats), venv)
    venv.training, venv.norm_reward = True, unit.normalize_reward
    return venv, PPO.load(str(zip_path), env=venv, device="cpu", tensorboard_log=tb)


def train_unit(unit: Unit, log: Callable[[str], None] = print, callbacks: Sequence[Any] = (),
               before_learn: Callable[[Any, Any], None] | None = None,
               after_learn: Callable[[Any], None] | None = None) -> dict[str, Any]:
    """Train (or resume, or skip) ``unit`` up to ``unit.timesteps``. Returns ``start`` (timesteps found),
    ``timesteps`` (now), ``trained_this_run``, ``wall_s``, ``steps_per_s``, ``checkpoint`` (the latest
    :class:`Checkpoint`), ``ep_returns`` (SB3's last 100 episode returns of this run) and ``skipped``.
    ``callbacks`` are added to the run's SB3 callbacks; ``before_learn(model, venv)`` runs just before learning,
    ``after_learn(model)`` after it (before the final checkpoint)."""
    from stable_baselines3.common.vec_env import VecNormalize

    unit_dir = Path(unit.unit_dir)
    unit_dir.mkdir(parents=True, exist_ok=True)
    meta = dict(unit.meta)
    old = read_json(unit_dir / "run.json")
    if old is not None:
        diff = {k: (old.get(k), v) for k, v in meta.items() if k not in unit.meta_unchecked and old.get(k) != v}
        if diff:
            raise UserError(f"{unit_dir} was started with different settings "
                            f"{ {k: f'{a!r} -> {b!r}' for k, (a, b) in diff.items()} }; rerun with the original "
                            "settings or use another run directory")
    else:
        write_json(unit_dir / "run.json", meta)

    ckpts = list_checkpoints(unit_dir)
    start = ckpts[-1].steps if ckpts else 0
    if ckpts and start >= unit.timesteps:
        log(f"{unit.log_prefix} already done: latest checkpoint has {start} >= {unit.timesteps} timesteps, "
            "skipping training")
        return {"start": start, "timesteps": start, "trained_this_run": 0, "wall_s": 0.0, "steps_per_s": None,
                "checkpoint": ckpts[-1], "ep_returns": [], "skipped": True}

    PPO = ppo_class(unit.algo)
    venv: Any = unit.make_venv(start)
    tb = str(unit.tb_dir if unit.tb_dir is not None else unit_dir / "tb")
    gamma = float(unit.ppo.get("gamma", 0.99))
    if ckpts:
        last = ckpts[-1]
        log(f"{unit.log_prefix} resuming from {last.zip_path.name} ({start} timesteps) for "
            f"{unit.timesteps - start} more")
        venv, model = _load_policy(PPO, last.zip_path, last.vecnormalize_path, venv, unit, tb)
        model.set_random_seed(unit.seed + start)
    elif unit.init_from is not None:
        init = Path(unit.init_from)
        stats = init.with_name(init.stem + "_vecnormalize.pkl")
        if not init.exists() or not stats.exists():
            raise FileNotFoundError(f"warm start: need {init} and {stats}")
        log(f"{unit.log_prefix} PPO warm-started from {init} for {unit.timesteps} timesteps ({unit.algo} PPO, "
            f"{venv.num_envs} envs)")
        try:
            venv, model = _load_policy(PPO, init, stats, venv, unit, tb)
        except ValueError as e:                    # SB3: observation/action spaces differ
            raise UserError(f"warm start from {init}: {e}") from None
        model.num_timesteps = 0
        model.set_random_seed(unit.seed)
        save_checkpoint(model, unit_dir)   # step 0: the starting policy; marks the unit started
    else:
        log(f"{unit.log_prefix} PPO from scratch for {unit.timesteps} timesteps ({unit.algo} PPO, "
            f"{venv.num_envs} envs)")
        venv = VecNormalize(venv, norm_obs=unit.normalize_obs, norm_reward=unit.normalize_reward, gamma=gamma)
        model = PPO("MlpPolicy", venv, seed=unit.seed, device="cpu", tensorboard_log=tb, verbose=0,
                    policy_kwargs=dict(unit.policy_kwargs) or None, **dict(unit.ppo))
        save_checkpoint(model, unit_dir)   # step 0: the untrained policy; marks the unit started
    run_callbacks = [periodic_checkpoint(unit_dir, unit.checkpoint_every), episodic_return(),
                     tqdm_progress(unit.timesteps, unit.progress, unit.name), *callbacks]
    if before_learn is not None:
        before_learn(model, venv)
    t0 = time.perf_counter()
    model.learn(total_timesteps=unit.timesteps - start, callback=run_callbacks, reset_num_timesteps=False,
                tb_log_name="ppo", progress_bar=False)
    wall = time.perf_counter() - t0
    if after_learn is not None:
        after_learn(model)
    ck = save_checkpoint(model, unit_dir)
    venv.close()
    done = ck.steps - start
    rate = done / wall if wall > 0 else None
    log(f"{unit.log_prefix} {done} timesteps in {wall:.1f} s ({rate:.0f} steps/s); checkpoint {ck.zip_path}"
        if rate else f"{unit.log_prefix} checkpoint {ck.zip_path}")
    return {"start": start, "timesteps": ck.steps, "trained_this_run": done, "wall_s": round(wall, 3),
            "steps_per_s": round(rate, 1) if rate else None, "checkpoint": ck,
            "ep_returns": [float(e["r"]) for e in model.ep_info_buffer], "skipped": False}

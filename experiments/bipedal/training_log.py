"""Log every transition of an SB3 training run as pretraining data (paper D.1 step 1: the MV-SSM is pretrained on
the data of the expert's whole PPO run, falls and clumsy early gaits included).

:func:`training_logger` is an SB3 callback. At each environment step it takes, per env, the RAW observation the
policy acted on (VecNormalize's original observation), the action as the simulator applied it (clipped to the
action space), the raw reward and whether the episode ended. Finished episodes are buffered and written as
:class:`f2c_core.dataset.Trajectories` parts of about ``chunk_steps`` steps:

    DIR/part_<timesteps at the flush, 12 digits>.npz

written atomically, so a killed run leaves only whole parts. The episodes still open when training stops are
dropped (they were never finished). On resume from a checkpoint at S timesteps, :func:`prune_after` removes
the parts flushed after S (the resumed run trains those steps again, with other random draws), so the log
holds each timestep of the run once. :func:`load_training_log` concatenates the parts.
"""
from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from f2c_core.actions import ActionEncoding
from f2c_core.dataset import Trajectories
from f2c_core.views import ViewSpec
from sim_bridges.bipedal.env import split_views

__all__ = ["list_parts", "load_training_log", "prune_after", "training_logger"]

PART_RE = re.compile(r"^part_(\d{12})\.npz$")


def list_parts(log_dir: str | Path) -> list[tuple[int, Path]]:
    """(timesteps at the flush, path) of every part in ``log_dir``, in order."""
    d = Path(log_dir)
    if not d.is_dir():
        return []
    out = [(int(m.group(1)), p) for p in d.iterdir() if (m := PART_RE.match(p.name))]
    return sorted(out)


def prune_after(log_dir: str | Path, steps: int) -> list[Path]:
    """Remove the parts flushed after ``steps`` timesteps (a run resumed from a checkpoint at ``steps``)."""
    removed = [p for s, p in list_parts(log_dir) if s > steps]
    for p in removed:
        p.unlink()
    return removed


def load_training_log(log_dir: str | Path) -> Trajectories | None:
    """All parts of ``log_dir`` as one Trajectories (None when there are none)."""
    parts = [Trajectories.load(p) for _, p in list_parts(log_dir)]
    return Trajectories.concatenate(parts) if parts else None


def training_logger(log_dir: str | Path, views: Sequence[ViewSpec], chunk_steps: int = 100_000,
                    envs: int | None = None) -> Any:
    """An SB3 callback logging the transitions of the first ``envs`` training envs (None: all) into ``log_dir``.

    The training env must be a VecNormalize (its ``get_original_obs`` / ``get_original_reward`` give the raw
    values) over envs with a flat Box observation split by ``views``' indices.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    log_dir = Path(log_dir)
    views = list(views)

    class TrainingLog(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.open: list[list[tuple[np.ndarray, np.ndarray, float, bool]]] = []
            self.done: list[list[tuple[np.ndarray, np.ndarray, float, bool]]] = []
            self.n_done = 0
            self.prev_obs: np.ndarray | None = None
            self.n_envs = 0

        def _on_training_start(self) -> None:
            log_dir.mkdir(parents=True, exist_ok=True)
            vn = self.model.get_vec_normalize_env()
            if vn is None:
                raise RuntimeError("the training log needs a VecNormalize training env (for the raw observations)")
            self.vn = vn
            self.n_envs = self.training_env.num_envs if envs is None else min(int(envs), self.training_env.num_envs)
            self.open = [[] for _ in range(self.n_envs)]
            self.prev_obs = np.array(vn.get_original_obs()[: self.n_envs], np.float32)   # the reset observations
            # a_{t-1} as the model sees it: clipped floats, or one-hots of a multi-discrete action
            self.encoding = ActionEncoding.from_space(self.training_env.action_space)

        def _on_step(self) -> bool:
            act = self.encoding.encode_batch(np.asarray(self.locals["actions"]).reshape(self.training_env.num_envs, -1))
            rew = self.vn.get_original_reward()
            dones = self.locals["dones"]
            for i in range(self.n_envs):
                self.open[i].append((self.prev_obs[i], act[i], float(rew[i]), bool(dones[i])))
                if dones[i]:
                    self.done.append(self.open[i])
                    self.n_done += len(self.open[i])
                    self.open[i] = []
            self.prev_obs = np.array(self.vn.get_original_obs()[: self.n_envs], np.float32)  # after auto-reset
            if self.n_done >= chunk_steps:
                self.flush()
            return True

        def flush(self) -> None:
            if not self.done:
                return
            steps = [s for ep in self.done for s in ep]
            starts = np.concatenate([np.arange(len(ep)) == 0 for ep in self.done])
            flat = np.stack([s[0] for s in steps])
            traj = Trajectories(views, split_views(flat, views), np.stack([s[1] for s in steps]),
                                np.array([s[2] for s in steps], np.float32), starts,
                                np.array([s[3] for s in steps], bool))
            path = log_dir / f"part_{int(self.model.num_timesteps):012d}.npz"
            tmp = log_dir / f".tmp_{path.name}"
            traj.save(tmp)
            os.replace(tmp, path)
            self.done, self.n_done = [], 0

        def _on_training_end(self) -> None:
            self.flush()

    return TrainingLog()

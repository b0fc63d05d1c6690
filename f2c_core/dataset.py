"""Trajectory arrays and the windowed sequence dataset the MV-SSM trains on (paper D.1).

A :class:`Trajectories` holds T consecutive steps of one or more episodes:
  obs[name]       [T, *shape] per view (float32; images may be uint8)
  actions         [T, A]  a_t, the action taken AFTER observing o_t
  rewards         [T]     r_t received for a_t
  episode_starts  [T]     True where o_t is the first observation of an episode
  dones           [T]     True where a_t ended the episode (terminated or truncated)
  masks           [T, V]  True where view v was observed at t (recorded data may miss views)
Saved as one ``.npz`` (``Trajectories.save``/``load``) with the view spec inside.

:class:`SequenceDataset` cuts windows of H steps that never cross an episode boundary and returns
time-major batches with ``prev_action[t] = a_{t-1}`` (zeros at an episode's first step): exactly the
(s_{t-1}, a_{t-1}) pairing the prior gets at acting time.
"""
from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from .views import ViewSpec, check_compatible, parse_views


@dataclass
class Trajectories:
    views: list[ViewSpec]
    obs: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    episode_starts: np.ndarray
    dones: np.ndarray
    masks: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        T = len(self.actions)
        if self.masks is None:
            self.masks = np.ones((T, len(self.views)), dtype=bool)
        if self.actions.ndim != 2:
            raise ValueError(f"actions must be [T, A], got shape {self.actions.shape}")
        for v in self.views:
            if v.name not in self.obs:
                raise ValueError(f"trajectories lack observations for view {v.name!r}")
            x = self.obs[v.name]
            if x.shape != (T, *v.shape):
                raise ValueError(f"view {v.name!r}: observations have shape {x.shape}, expected {(T, *v.shape)}")
        for name, arr in (("rewards", self.rewards), ("episode_starts", self.episode_starts),
                          ("dones", self.dones), ("masks", self.masks)):
            if len(arr) != T:
                raise ValueError(f"{name} has {len(arr)} steps, actions have {T}")
        if T and not self.episode_starts[0]:
            raise ValueError("the first step must start an episode (episode_starts[0] must be True)")

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def action_dim(self) -> int:
        return int(self.actions.shape[1])

    def episodes(self) -> list[tuple[int, int]]:
        """(start, end) index pairs, end exclusive."""
        starts = np.flatnonzero(self.episode_starts).tolist()
        return list(zip(starts, starts[1:] + [len(self)]))

    def episode_returns(self) -> np.ndarray:
        return np.array([self.rewards[a:b].sum() for a, b in self.episodes()])

    def select_episodes(self, idx: Sequence[int]) -> Trajectories:
        eps = self.episodes()
        rows = np.concatenate([np.arange(*eps[i]) for i in idx]) if len(idx) else np.zeros(0, dtype=int)
        return Trajectories(self.views, {k: v[rows] for k, v in self.obs.items()}, self.actions[rows],
                            self.rewards[rows], self.episode_starts[rows], self.dones[rows], self.masks[rows])

    @staticmethod
    def concatenate(parts: Sequence[Trajectories]) -> Trajectories:
        if not parts:
            raise ValueError("nothing to concatenate")
        for p in parts[1:]:
            check_compatible(parts[0].views, p.views, "second dataset")
        cat = np.concatenate
        return Trajectories(parts[0].views, {v.name: cat([p.obs[v.name] for p in parts]) for v in parts[0].views},
                            cat([p.actions for p in parts]), cat([p.rewards for p in parts]),
                            cat([p.episode_starts for p in parts]), cat([p.dones for p in parts]),
                            cat([p.masks for p in parts]))

    def save(self, path: str | Path) -> None:
        arrays = {f"obs/{k}": v for k, v in self.obs.items()}
        np.savez_compressed(path, __views__=np.array(json.dumps([v.to_dict() for v in self.views])),
                            actions=self.actions, rewards=self.rewards, episode_starts=self.episode_starts,
                            dones=self.dones, masks=self.masks, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> Trajectories:
        with np.load(path, allow_pickle=False) as z:
            views = parse_views(json.loads(str(z["__views__"])))
            return cls(views, {v.name: z[f"obs/{v.name}"] for v in views}, z["actions"].astype(np.float32),
                       z["rewards"].astype(np.float32), z["episode_starts"].astype(bool), z["dones"].astype(bool),
                       z["masks"].astype(bool))


def split_episodes(traj: Trajectories, val_fraction: float, seed: int) -> tuple[list[int], list[int]]:
    """Seeded train/validation split by whole episodes (paper D.1: about 0.8 / 0.2)."""
    n = len(traj.episodes())
    perm = np.random.default_rng(seed).permutation(n)
    n_val = int(round(val_fraction * n)) if n > 1 else 0
    n_val = min(max(n_val, 1 if (val_fraction > 0 and n > 1) else 0), n - 1)
    return sorted(perm[n_val:].tolist()), sorted(perm[:n_val].tolist())


def normalization_stats(traj: Trajectories, views: Sequence[ViewSpec], d_max: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension mean/std of the observed steps of each normalised real view, padded [V_vec, d_max]."""
    vec_views = [v for v in views if v.is_vector]
    mean = np.zeros((len(vec_views), d_max), np.float32)
    std = np.ones((len(vec_views), d_max), np.float32)
    for i, v in enumerate(vec_views):
        if not v.normalize or v.kind != "real":
            continue
        x = traj.obs[v.name][traj.masks[:, views.index(v)]]
        if len(x):
            mean[i, : v.size] = x.mean(0)
            std[i, : v.size] = np.maximum(x.std(0), 1e-3)
    return mean, std


class SequenceDataset:
    """Windows of ``seq_len`` steps inside episodes; time-major torch batches for :class:`MVSSM`.

    action_lag: ``prev_action[t] = a_{t - action_lag}``. 1 is the correct pairing (s_{t-1}, a_{t-1});
    2 reproduces the off-by-one of the official code and exists only to test that it hurts.
    """

    def __init__(self, traj: Trajectories, seq_len: int, action_lag: int = 1):
        if seq_len < 1:
            raise ValueError("seq_len must be >= 1")
        self.traj = traj
        self.views = traj.views
        self.seq_len = seq_len
        vec_views = [v for v in self.views if v.is_vector]
        self.d_max = max((v.size for v in vec_views), default=0)
        T = len(traj)
        self.vec = np.zeros((T, len(vec_views), self.d_max), np.float32)
        for i, v in enumerate(vec_views):
            self.vec[:, i, : v.size] = traj.obs[v.name]
        self.images = [traj.obs[v.name] for v in self.views if not v.is_vector]
        self.prev_action = np.zeros_like(traj.actions, dtype=np.float32)
        self.starts: list[int] = []
        skipped = 0
        for a, b in traj.episodes():
            if action_lag > 0 and b - a > action_lag:
                self.prev_action[a + action_lag : b] = traj.actions[a : b - action_lag]
            if b - a >= seq_len:
                self.starts.extend(range(a, b - seq_len + 1))
            else:
                skipped += 1
        self.skipped_episodes = skipped
        self.starts_arr = np.asarray(self.starts, dtype=np.int64)
        self.masks = traj.masks

    def __len__(self) -> int:
        return len(self.starts_arr)

    def batch(self, starts: np.ndarray) -> dict[str, torch.Tensor | list[torch.Tensor]]:
        """Windows starting at ``starts`` -> dict of time-major tensors [H, B, ...]."""
        idx = (starts[None, :] + np.arange(self.seq_len)[:, None])           # [H, B]
        mask = torch.from_numpy(self.masks[idx]).float()
        return {
            "vec": torch.from_numpy(self.vec[idx]),
            "images": [torch.from_numpy(im[idx]) for im in self.images],
            "prev_action": torch.from_numpy(self.prev_action[idx]),
            "mask": mask,
            "target_mask": mask.clone(),
        }

    def iterate(self, batch_size: int, rng: np.random.Generator | None = None, drop_last: bool = False,
                skip_batches: int = 0) -> Iterator[dict[str, torch.Tensor | list[torch.Tensor]]]:
        """One pass over all windows (shuffled when ``rng`` is given; the permutation is drawn at the first
        ``next``), leaving out the first ``skip_batches`` batches of that pass (a resumed epoch)."""
        order = rng.permutation(len(self)) if rng is not None else np.arange(len(self))
        stop = len(order) - (len(order) % batch_size if drop_last else 0)
        for i in range(int(skip_batches) * batch_size, stop, batch_size):
            yield self.batch(self.starts_arr[order[i : i + batch_size]])

"""Quality of a pretrained latent belief, measured without RL on held-out episodes (project issue 10).

  * :func:`active_dimensions`: how many latent dimensions carry information. For the belief filtered with
    every view present, ratio_d = std over all steps of the belief mean mu_d / sqrt(mean over steps of the
    posterior variance of d); dimension d is active when ratio_d > threshold (0.5). A collapsed dimension
    sits at the prior: its mean barely moves while its posterior std stays near 1.
  * :func:`fit_linear_probe` / :func:`probe_scores`: ridge regression (closed form, unpenalised bias) from the
    belief mean to the true flat observation (every vector view's values concatenated, standardised with the
    fit split's statistics), scored as R^2 averaged over target dimensions and MSE in standardised units.
  * :func:`representation_quality`: both on one model, the probe with k = 0..V-1 views dropped at random at
    every step (paper 5.1). The reconstruction of missing views (paper E.2.3) is f2c_core.evaluate.

Works for MV-SSMs (Eq. 11 filter from each episode's first step) and for CMC (average of the available views'
embeddings, :meth:`CMC.represent`; deterministic, so it has no active-dimension count).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from .dataset import SequenceDataset, Trajectories, split_episodes
from .evaluate import episode_inputs, filter_episode_output
from .missing import RandomK
from .mvssm import MVSSM


def activity_ratio(mean: np.ndarray, var: np.ndarray) -> np.ndarray:
    """ratio_d = std over steps of mean[:, d] / sqrt(mean over steps of var[:, d]); mean, var [N, D] -> [D]."""
    mean = np.asarray(mean, np.float64).reshape(-1, np.shape(mean)[-1])
    var = np.asarray(var, np.float64).reshape(-1, np.shape(var)[-1])
    return mean.std(0) / np.sqrt(var.mean(0))


def active_dimensions(mean: np.ndarray, var: np.ndarray, threshold: float = 0.5) -> tuple[int, np.ndarray]:
    """Active latent dimensions: (number with activity_ratio > threshold, the ratio vector [D])."""
    ratio = activity_ratio(mean, var)
    return int((ratio > threshold).sum()), ratio


@dataclass
class LinearProbe:
    """y = x @ weight + bias."""

    weight: np.ndarray  # [D, P]
    bias: np.ndarray    # [P]

    def predict(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, np.float64) @ self.weight + self.bias


def fit_linear_probe(x: np.ndarray, y: np.ndarray, ridge: float = 1e-3) -> LinearProbe:
    """Ridge regression of y [N, P] on x [N, D] in closed form, on centred data so the bias is not penalised:
    W = (Xc^T Xc / N + ridge I)^-1 Xc^T Yc / N, b = mean(y) - mean(x) W."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    xm, ym = x.mean(0), y.mean(0)
    xc, yc = x - xm, y - ym
    n = len(x)
    w = np.linalg.solve(xc.T @ xc / n + ridge * np.eye(x.shape[1]), xc.T @ yc / n)
    return LinearProbe(w, ym - xm @ w)


def probe_scores(probe: LinearProbe, x: np.ndarray, y: np.ndarray, min_var: float = 1e-8) -> dict[str, float]:
    """R^2 per target dimension (1 - SSE / SST, SST about the scored data's own mean) averaged over the dimensions
    whose variance there exceeds min_var (constant ones have no R^2; their count is n_targets' complement), and the
    MSE over all dimensions and steps."""
    y = np.asarray(y, np.float64)
    sse = ((probe.predict(x) - y) ** 2).mean(0)
    var = y.var(0)
    ok = var > min_var
    r2 = float((1.0 - sse[ok] / var[ok]).mean()) if ok.any() else float("nan")
    return {"r2": r2, "mse": float(sse.mean()), "n_targets": int(ok.sum())}


def flat_targets(traj: Trajectories, start: int, end: int) -> np.ndarray:
    """The true flat observation of steps start..end-1: every vector view's raw values in spec order -> [T, P]."""
    return np.concatenate([traj.obs[v.name][start:end].reshape(end - start, -1) for v in traj.views if v.is_vector],
                          axis=1).astype(np.float64)


@torch.no_grad()
def episode_beliefs(model: nn.Module, traj: Trajectories, ks: Sequence[int], seed: int = 0,
                    max_steps_per_episode: int = 0) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """Per episode, (belief means [T, K, D], posterior variances [T, K, D] or None for CMC): column j with ks[j]
    views dropped uniformly at random at every step (RandomK, seeded; never a view the data lacks). MV-SSM:
    the filter (means, no sampling) from the episode's first step; CMC: :meth:`CMC.represent`."""
    model.eval()
    ds = SequenceDataset(traj, 1)
    rng = np.random.default_rng(seed)
    V = model.n_views
    out: list[tuple[np.ndarray, np.ndarray | None]] = []
    for a, b in traj.episodes():
        if max_steps_per_episode:
            b = min(b, a + max_steps_per_episode)
        masks = np.stack([RandomK(k).sample(b - a, V, rng) for k in ks], axis=1) & traj.masks[a:b, None]
        masks_t = torch.from_numpy(masks)
        if isinstance(model, MVSSM):
            f = filter_episode_output(model, ds, a, b, masks_t)
            out.append((f.post_mu.numpy(), f.post_logvar.exp().numpy()))
        else:
            vec, images, _ = episode_inputs(ds, a, b, len(ks))
            out.append((model.represent(vec, images, masks_t).numpy(), None))
    return out


def representation_quality(model: nn.Module, traj: Trajectories, ks: Sequence[int] | None = None,
                           threshold: float = 0.5, seed: int = 0, fit_fraction: float = 0.5, ridge: float = 1e-3,
                           max_steps_per_episode: int = 0) -> dict[str, Any]:
    """Active dimensions and the linear probe of one model on held-out episodes -> a JSON-ready dict.

    ks: missing views per step (default 0..V-1; 0 is always included). Active dimensions: from the all-views
    beliefs of every episode (None for CMC). Probe: the episodes are split (seeded, by episode, ``fit_fraction``
    of them to fit); the probe is ALWAYS fitted on the fit split's all-views (k = 0) beliefs, then scored on the
    score split's beliefs filtered under each k: so R^2 at k > 0 measures how well the belief keeps the
    all-views code of the state when views go missing, with one fixed read-out. Targets are standardised with
    the fit split's mean and std (a constant dimension keeps std 1). Steps where the data lacks a vector view
    are left out of the probe. With fewer than 2 episodes there is no probe (``probe`` None).
    """
    V = model.n_views
    ks = sorted({0, *(range(V) if ks is None else ks)})
    beliefs = episode_beliefs(model, traj, ks, seed, max_steps_per_episode)
    episodes = traj.episodes()
    res: dict[str, Any] = {"ks": ks, "latent_dim": int(beliefs[0][0].shape[-1]), "n_episodes": len(episodes),
                           "n_steps": int(sum(len(mu) for mu, _ in beliefs)), "active": None, "probe": None}
    if beliefs[0][1] is not None:
        mean = np.concatenate([mu[:, 0] for mu, _ in beliefs])
        var = np.concatenate([v[:, 0] for _, v in beliefs])
        count, ratio = active_dimensions(mean, var, threshold)
        res["active"] = {"count": count, "threshold": threshold, "ratio": ratio.tolist()}
    fit_eps, score_eps = split_episodes(traj, 1.0 - fit_fraction, seed)
    if not fit_eps or not score_eps:
        return res
    vec_idx = [i for i, v in enumerate(traj.views) if v.is_vector]

    def rows(eps: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        """Beliefs [N, K, D] and raw targets [N, P] of the steps of these episodes where the data has every view."""
        x, y = [], []
        for e in eps:
            mu = beliefs[e][0]
            a = episodes[e][0]
            keep = traj.masks[a:a + len(mu)][:, vec_idx].all(1)
            x.append(mu[keep])
            y.append(flat_targets(traj, a, a + len(mu))[keep])
        return np.concatenate(x), np.concatenate(y)

    x_fit, y_fit = rows(fit_eps)
    x_score, y_score = rows(score_eps)
    y_mean, y_std = y_fit.mean(0), y_fit.std(0)
    y_std[y_std < 1e-6] = 1.0
    probe = fit_linear_probe(x_fit[:, 0], (y_fit - y_mean) / y_std, ridge)
    y_score = (y_score - y_mean) / y_std
    res["probe"] = {"fit_episodes": fit_eps, "score_episodes": score_eps, "ridge": ridge,
                    "by_k": [{"k": k, **probe_scores(probe, x_score[:, j], y_score)} for j, k in enumerate(ks)]}
    return res

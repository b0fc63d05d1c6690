"""Missing-view evaluation of a trained MV-SSM: reconstruct the views it did not see (paper E.2.3).

For a missing-view pattern, each held-out episode is filtered from its first step with the pattern's
mask (belief means, no sampling); the decoders of the MISSING views then predict them from the
belief. The error of a view is its mean squared error in standardised units (real views) or the
Brier score of the decoded probability (binary views), averaged over the steps where it was missing.

  * :func:`fixed_subset_table`: every non-empty proper subset of views missing for whole episodes
    (Table 3), grouped by subset size.
  * :func:`random_k_table`: k views dropped at random at every step (paper 5.1), k = 1..V-1.
"""
from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from .dataset import SequenceDataset, Trajectories
from .missing import RandomK
from .mvssm import MVSSM, FilterOutput


def episode_inputs(ds: SequenceDataset, start: int, end: int, S: int
                   ) -> tuple[torch.Tensor, list[torch.Tensor], torch.Tensor]:
    """One episode's raw inputs repeated for S masks: (vec [T, S, V_vec, d_max], images [T, S, ...] each,
    prev_action [T, S, A])."""
    T = end - start
    vec = torch.from_numpy(ds.vec[start:end]).unsqueeze(1).expand(T, S, *ds.vec.shape[1:])
    images = [torch.from_numpy(im[start:end]).unsqueeze(1).expand(T, S, *im.shape[1:]) for im in ds.images]
    pa = torch.from_numpy(ds.prev_action[start:end]).unsqueeze(1).expand(T, S, -1)
    return vec, images, pa


@torch.no_grad()
def filter_episode_output(model: MVSSM, ds: SequenceDataset, start: int, end: int, masks: torch.Tensor
                          ) -> FilterOutput:
    """The filter (belief means, no sampling) over one episode under S masks at once: masks [T, S, V]."""
    vec, images, pa = episode_inputs(ds, start, end, masks.shape[1])
    return model.filter(vec, images, pa, masks.float(), sample=False)


def filter_episode(model: MVSSM, ds: SequenceDataset, start: int, end: int, masks: torch.Tensor) -> torch.Tensor:
    """Belief means of one episode under S masks at once: masks [T, S, V] -> [T, S, D]."""
    return filter_episode_output(model, ds, start, end, masks).post_mu


@torch.no_grad()
def view_errors(model: MVSSM, vec: torch.Tensor, images: Sequence[torch.Tensor], s: torch.Tensor) -> torch.Tensor:
    """Per-view reconstruction error of decoding s [N, D] against raw views -> [V, N] (spec order)."""
    out_vec, out_img = model.decode(s)
    errs = []
    if out_vec is not None:
        target = model.normalize(vec).transpose(0, 1)
        pred = torch.where(model.is_binary, torch.sigmoid(out_vec), out_vec)
        tgt = torch.where(model.is_binary, vec.transpose(0, 1), target)
        se = (pred - tgt) ** 2 * model.dim_mask
        errs.append(se.sum(-1) / model.dim_mask.sum(-1))
    for dec, img in zip(out_img, images):
        errs.append(((dec - model.image_to_float(img).reshape(dec.shape)) ** 2).flatten(1).mean(-1).unsqueeze(0))
    return model._to_spec_order(torch.cat(errs, 0))


@torch.no_grad()
def missing_view_errors(model: MVSSM, traj: Trajectories, masks_fn, n_masks: int,
                        max_steps_per_episode: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Sum of errors and counts of missing (and truly observed) views: ([S, V], [S, V]).

    masks_fn(T, episode_index) -> bool[T, S, V] masks for one episode.
    """
    model.eval()
    ds = SequenceDataset(traj, 1)
    V = model.n_views
    err_sum = np.zeros((n_masks, V))
    count = np.zeros((n_masks, V))
    for e, (a, b) in enumerate(traj.episodes()):
        if max_steps_per_episode:
            b = min(b, a + max_steps_per_episode)
        T = b - a
        masks = torch.from_numpy(masks_fn(T, e))
        post = filter_episode(model, ds, a, b, masks)                       # [T, S, D]
        S = masks.shape[1]
        vec = torch.from_numpy(ds.vec[a:b]).unsqueeze(1).expand(T, S, *ds.vec.shape[1:])
        vec = vec.reshape(T * S, *ds.vec.shape[1:])
        imgs = [torch.from_numpy(im[a:b]).unsqueeze(1).expand(T, S, *im.shape[1:]).reshape(T * S, *im.shape[1:])
                for im in ds.images]
        err = view_errors(model, vec, imgs, post.reshape(T * S, -1)).view(V, T, S).permute(1, 2, 0)  # [T, S, V]
        observed = torch.from_numpy(traj.masks[a:b]).unsqueeze(1)            # the data had the view
        missing = (~masks) & observed
        err_sum += (err * missing).sum(0).numpy()
        count += missing.sum(0).numpy()
    return err_sum, count


def fixed_subset_table(model: MVSSM, traj: Trajectories, max_steps_per_episode: int = 0) -> list[dict]:
    """Table 3: every non-empty proper subset of views missing over whole episodes."""
    V = model.n_views
    names = [v.name for v in model.views]
    subsets = [c for k in range(1, V) for c in itertools.combinations(range(V), k)]
    base = np.ones((len(subsets), V), bool)
    for i, c in enumerate(subsets):
        base[i, list(c)] = False
    err, cnt = missing_view_errors(model, traj, lambda T, e: np.broadcast_to(base, (T, *base.shape)).copy(),
                                   len(subsets), max_steps_per_episode)
    rows = []
    for i, c in enumerate(subsets):
        per_view = err[i, list(c)] / np.maximum(cnt[i, list(c)], 1)
        rows.append({"missing": [names[j] for j in c], "k": len(c), "error": float(per_view.mean()),
                     "per_view": {names[j]: float(x) for j, x in zip(c, per_view)}})
    return rows


def random_k_table(model: MVSSM, traj: Trajectories, ks: Sequence[int] | None = None, seed: int = 0,
                   max_steps_per_episode: int = 0) -> list[dict]:
    """Reconstruction error of the missing views with k views dropped at random at every step."""
    V = model.n_views
    ks = list(ks) if ks is not None else list(range(1, V))
    rng = np.random.default_rng(seed)

    def masks(T: int, e: int) -> np.ndarray:
        return np.stack([RandomK(k).sample(T, V, rng) for k in ks], axis=1)

    err, cnt = missing_view_errors(model, traj, masks, len(ks), max_steps_per_episode)
    return [{"k": k, "error": float(err[i].sum() / max(cnt[i].sum(), 1))} for i, k in enumerate(ks)]


def summarize_by_k(rows: Sequence[dict]) -> dict[int, float]:
    """Mean error over subsets of equal size (the columns of Table 3), plus 0 -> mean of all cases."""
    out: dict[int, float] = {}
    for k in sorted({r["k"] for r in rows}):
        out[k] = float(np.mean([r["error"] for r in rows if r["k"] == k]))
    out[0] = float(np.mean([r["error"] for r in rows]))
    return out


def format_table(headers: Sequence[str], rows: Sequence[Sequence]) -> str:
    cells = [[str(h) for h in headers]] + [[f"{c:.4f}" if isinstance(c, float) else str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    line = lambda r: "  ".join(c.rjust(w) for c, w in zip(r, widths))  # noqa: E731
    return "\n".join([line(cells[0]), "  ".join("-" * w for w in widths)] + [line(r) for r in cells[1:]])


def plot_errors(results: dict[str, dict[int, float]], path: str | Path, title: str) -> None:
    """Bar/line plot of reconstruction error against the number of missing views, one line per model."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for name, by_k in results.items():
        ks = sorted(k for k in by_k if k > 0)
        ax.plot(ks, [by_k[k] for k in ks], marker="o", label=name)
    ax.set_xlabel("number of missing views")
    ax.set_ylabel("reconstruction error of missing views")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)

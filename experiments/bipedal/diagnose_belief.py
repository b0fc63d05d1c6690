"""Why a belief diverges (issue 10 step 5): per MV-SSM checkpoint, on recorded episodes, the filter with k views
missing at random at every step (k = 0..V, V = the transition prior alone) and three suspects measured apart:

* **the prior unrolled on missing views**: the spectral radius of the transition mean's Jacobian
  d mu_0(s, a) / d s at belief states of the complete-view filter (> 1: the map stretches the belief, and with the
  views gone nothing pulls it back), and the largest |belief mean| per k;
* **the unregularised encoders**: the per-view posterior std r^v(s | o^v) (tiny stds let one view's precision
  dominate the fusion of Eq. 11) and the prior's std;
* **divergence, counted**: the fraction of steps and of episodes whose fused mean hits the +-MEAN_LIMIT clamp.

    python -m experiments.bipedal.diagnose_belief --checkpoint runs/diag/slac_s0/best.pt \\
        runs/bipedal_paper/pretrain/f2c_s0/best.pt --data runs/bipedal_v2/data/trajectories.npz --out runs/diag

Writes ``OUT/diagnosis.{md,json}``. The episodes are the LAST ``--episodes`` of the file (the validation side of
no particular split; the point is the model's dynamics, not a score).
"""
from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["diagnose", "main"]


def diagnose(checkpoint: str | Path, data: str | Path, episodes: int = 20, max_steps: int = 500,
             jacobian_states: int = 200, seed: int = 0) -> dict[str, Any]:
    """The measures of the module docstring for one checkpoint."""
    import torch

    from f2c_core.checkpoint import load_model
    from f2c_core.dataset import SequenceDataset, Trajectories
    from f2c_core.gaussian import MEAN_LIMIT
    from f2c_core.representation import episode_beliefs

    torch.set_num_threads(1)
    traj = Trajectories.load(data)
    model, ckpt = load_model(checkpoint, traj.views)
    n_eps = len(traj.episodes())
    traj = traj.select_episodes(list(range(max(0, n_eps - episodes), n_eps)))
    V = model.n_views
    ks = list(range(V + 1))
    beliefs = episode_beliefs(model, traj, ks, seed=seed, max_steps_per_episode=max_steps)
    limit = 0.999 * MEAN_LIMIT
    by_k = {}
    for j, k in enumerate(ks):
        means = [m[:, j] for m, _ in beliefs]                          # [T, D] per episode
        hit = [np.abs(m).max(-1) >= limit for m in means]
        by_k[k] = {"max_abs_mean": float(max(np.abs(m).max() for m in means)),
                   "median_abs_mean": float(np.median(np.concatenate([np.abs(m).max(-1) for m in means]))),
                   "clamped_steps": float(np.mean(np.concatenate(hit))),
                   "clamped_episodes": float(np.mean([h.any() for h in hit]))}
    # the complete-view belief states (and their data rows) where the transition and the encoders are looked at
    ds = SequenceDataset(traj, 1)
    states = np.concatenate([m[:, 0] for m, _ in beliefs])
    rows = np.concatenate([np.arange(a, min(b, a + max_steps)) for a, b in traj.episodes()])
    pick = np.random.default_rng(seed).choice(len(states), size=min(jacobian_states, len(states)), replace=False)
    s_pick = torch.from_numpy(states[pick]).float()
    a_pick = torch.from_numpy(ds.prev_action[rows[pick]]).float()
    radii, prior_std = [], None
    if getattr(model.cfg, "transition", "none") != "none":
        for s_t, a_t in zip(s_pick, a_pick, strict=True):
            jac = torch.autograd.functional.jacobian(lambda x, a_t=a_t: model.transition(x[None], a_t[None])[0][0], s_t)
            radii.append(float(np.abs(np.linalg.eigvals(jac.numpy())).max()))
    with torch.no_grad():
        _, lv_v = model.encode_views(torch.from_numpy(ds.vec[rows[pick]]),
                                     [torch.from_numpy(im[rows[pick]]) for im in ds.images])
        enc_std = model._to_spec_order((0.5 * lv_v).exp().mean(dim=(1, 2))).numpy()   # [V] spec order
        if radii:
            prior_std = float((0.5 * model.transition(s_pick, a_pick)[1]).exp().mean())
    enc = {v.name: float(enc_std[i]) for i, v in enumerate(traj.views)}
    return {"checkpoint": str(checkpoint), "method": ckpt.get("method"), "episodes": len(traj.episodes()),
            "max_steps": max_steps, "by_k": by_k,
            "jacobian_spectral_radius": {"median": float(np.median(radii)) if radii else None,
                                         "p90": float(np.percentile(radii, 90)) if radii else None,
                                         "max": float(max(radii)) if radii else None,
                                         "fraction_above_1": float(np.mean(np.asarray(radii) > 1)) if radii else None,
                                         "states": len(radii)},
            "encoder_std": enc, "prior_std": prior_std}


def markdown(rows: Sequence[dict[str, Any]]) -> str:
    ks = sorted({int(k) for r in rows for k in r["by_k"]})
    out = ["| checkpoint | method | " + " | ".join(f"max abs mean k={k}" for k in ks) + " | clamped episodes k="
           f"{ks[-1]} | Jacobian radius median / p90 / max | > 1 | encoder std (mean over views) | prior std |",
           "|" + "---|" * (len(ks) + 7)]
    for r in rows:
        j = r["jacobian_spectral_radius"]
        jr = "-" if j["median"] is None else f"{j['median']:.2f} / {j['p90']:.2f} / {j['max']:.2f}"
        above = "-" if j["fraction_above_1"] is None else f"{100 * j['fraction_above_1']:.0f} %"
        enc = np.mean(list(r["encoder_std"].values()))
        prior = "-" if r["prior_std"] is None else f"{r['prior_std']:.3f}"
        out.append(f"| {r['checkpoint']} | {r['method']} | "
                   + " | ".join(f"{r['by_k'][k]['max_abs_mean']:.1f}" for k in ks)
                   + f" | {100 * r['by_k'][ks[-1]]['clamped_episodes']:.0f} % | {jr} | {above} | {enc:.3f} | {prior} |")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.bipedal.diagnose_belief", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", nargs="+", required=True, type=Path, help="MV-SSM checkpoints (best.pt)")
    p.add_argument("--data", required=True, type=Path, help="trajectories .npz")
    p.add_argument("--episodes", type=int, default=20, help="last episodes of the file to filter")
    p.add_argument("--max-steps", type=int, default=500, help="steps per episode")
    p.add_argument("--out", type=Path, required=True, help="writes OUT/diagnosis.{md,json}")
    args = p.parse_args(argv)
    for c in [*args.checkpoint, args.data]:
        if not c.exists():
            raise SystemExit(f"error: {c}: no such file")
    rows = [diagnose(c, args.data, args.episodes, args.max_steps) for c in args.checkpoint]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "diagnosis.json").write_text(json.dumps(rows, indent=1) + "\n")
    md = markdown(rows)
    (args.out / "diagnosis.md").write_text(md + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

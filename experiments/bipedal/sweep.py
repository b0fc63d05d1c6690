"""The likelihood-scale sweep of the F2C pretraining (issue 10 step 2; paper Eq. 10, D.1).

Eq. 10 weighs the reconstruction term sum_v log q^v(o^v | s) against the KL, CVIB and InfoNCE terms through the
decoders' Gaussian std (``model.decoder_std``, on standardised data): log q = -||o - mu||^2 / (2 std^2) + const,
so std = 1 weighs the squared error by 1/2 and std = 0.01 by 5,000 (the authors' code: 5,000 on the summed
squared error). Eq. 10's own coefficients stay as they are; only the likelihood's scale changes.

For each value: pretrain F2C (stage 2 with ``--set model.decoder_std=V``) into ``RUN/sweep/decoder_std_<V>/``
(its ``data/trajectories.npz`` links to RUN's), then score it on the VALIDATION episodes of its own split
(never the test episodes of stage 4): active latent dimensions, the linear probe's R^2 at k = 0..V-1 missing
views, the reconstruction of missing views at k = 1..V-1 (f2c_core.representation, f2c_core.evaluate); then
optionally a short PPO at k = 2 on the frozen latent (stage 3), evaluated on seeded episodes disjoint from stage
4's. Every step is cached; rerunning the command continues. Writes ``RUN/sweep/results.{md,json,png}``.

    python -m experiments.bipedal.sweep --run-dir runs/bipedal_v2 --values 1.0 0.3 0.1 0.03 \\
        --preset fast --set max_steps=15000 --policy-timesteps 300000 --workers 2
"""
from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.bipedal.evaluate import _read_json, _write_json

__all__ = ["main", "run_sweep", "sweep_dir"]

EVAL_SEED = 200_000
"""Base of the sweep's evaluation episode seeds (stage 4 uses 100,000: its episodes are never seen here)."""


def sweep_dir(run_dir: Path, value: float) -> Path:
    """``RUN/sweep/decoder_std_<value>``: a run directory of its own (pretrain/, policy/, eval/)."""
    return run_dir / "sweep" / f"decoder_std_{value:g}"


def _link_data(run_dir: Path, d: Path) -> Path:
    src = (run_dir / "data" / "trajectories.npz").resolve()
    if not src.exists():
        raise FileNotFoundError(f"no trajectory data {src}; run stage 1 first: python -m experiments.bipedal.collect "
                                f"--run-dir {run_dir}")
    dst = d / "data" / "trajectories.npz"
    dst.parent.mkdir(parents=True, exist_ok=True)
    if not dst.exists():
        dst.symlink_to(src)
    return dst


def pretrain_job(job: dict[str, Any]) -> dict[str, Any]:
    """One sweep value's stage-2 unit (module level: worker processes run it)."""
    from experiments.bipedal.pretrain import run_pretrain

    rows = run_pretrain(job["dir"], ["f2c"], [job["seed"]], job["presets"],
                        [*job["overrides"], f"model.decoder_std={job['value']}"], progress=job["progress"],
                        log=lambda _m: None)
    return rows[0]


def score_value(d: Path, seed: int, max_steps_per_episode: int, log: Callable[[str], None]) -> dict[str, Any]:
    """Active dims, probe and reconstruction of ``d``'s F2C on its validation episodes (cached in d/eval/)."""
    import torch

    from f2c_core.checkpoint import load_model
    from f2c_core.dataset import Trajectories, split_episodes
    from f2c_core.evaluate import random_k_table
    from f2c_core.representation import representation_quality

    ckpt = d / "pretrain" / f"f2c_s{seed}" / "best.pt"
    cache_path = d / "eval" / "validation_scores.json"
    request = {"checkpoint_mtime_ns": ckpt.stat().st_mtime_ns, "max_steps_per_episode": max_steps_per_episode}
    cache = _read_json(cache_path)
    if cache is not None and cache.get("request") == request:
        log(f"[sweep] {d.name}: validation scores up to date, skipping")
        return cache
    torch.set_num_threads(1)
    traj = Trajectories.load(d / "data" / "trajectories.npz")
    cfg = json.loads((d / "pretrain" / f"f2c_s{seed}" / "metrics.json").read_text())["config"]
    _, val_eps = split_episodes(traj, float(cfg["val_fraction"]), seed)      # the unit's own validation split
    val = traj.select_episodes(val_eps)
    model, _ = load_model(ckpt, expected_views=traj.views)
    q = representation_quality(model, val, seed=seed, max_steps_per_episode=max_steps_per_episode)
    recon = random_k_table(model, val, seed=seed, max_steps_per_episode=max_steps_per_episode)
    out = {"request": request, "val_episodes": len(val_eps), "val_steps": len(val), "representation": q,
           "reconstruction": recon}
    _write_json(cache_path, out)
    probe = " ".join(f"k{r['k']}={r['r2']:.2f}" for r in q["probe"]["by_k"]) if q["probe"] else "none (< 2 episodes)"
    log(f"[sweep] {d.name}: {q['active']['count']} active dims, probe R^2 {probe}, reconstruction "
        + " ".join(f"k{r['k']}={r['error']:.3f}" for r in recon))
    return out


def policy_value(d: Path, seed: int, k: int, timesteps: int, episodes: int, progress: bool,
                 log: Callable[[str], None]) -> dict[str, Any]:
    """Short PPO at ``k`` missing views on ``d``'s frozen F2C latent (stage 3) and its return on seeded episodes."""
    from experiments.bipedal.evaluate import EvalConfig, evaluate_unit
    from experiments.bipedal.policy import PolicyConfig, train_policy, unit_name

    cfg = PolicyConfig(timesteps=timesteps, checkpoint_every=max(timesteps // 5, 1), progress=progress)
    train_policy(d, "f2c", k, seed, cfg, log=log)
    ev = evaluate_unit(d, unit_name("f2c", k, seed), EvalConfig(ks=[k], episodes=episodes, seed=EVAL_SEED),
                       log=log)
    r = ev["by_k"][str(k)]
    return {"k": k, "timesteps": timesteps, "episodes": episodes, "mean_return": r["mean"], "std_return": r["std"]}


def run_sweep(run_dir: str | Path, values: Sequence[float], seed: int = 0, presets: Sequence[str] = (),
              overrides: Sequence[str] = (), policy_timesteps: int = 0, policy_k: int = 2, episodes: int = 5,
              max_steps_per_episode: int = 500, workers: int = 1, progress: bool = True,
              log: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Pretrain, score and (``policy_timesteps`` > 0) run a short PPO for every value; returns one row per value
    and writes RUN/sweep/results.{md,json,png}."""
    from experiments.bipedal.parallel import run_units

    run_dir = Path(run_dir)
    dirs = {f"{v:g}": sweep_dir(run_dir, v) for v in values}
    for d in dirs.values():
        _link_data(run_dir, d)
    jobs = {name: {"dir": str(d), "seed": seed, "presets": list(presets), "overrides": list(overrides),
                   "value": float(name), "progress": progress and workers == 1} for name, d in dirs.items()}
    trained: dict[str, dict[str, Any]] = {}
    if workers > 1:
        run_units(pretrain_job, jobs, workers, lambda n, r: trained.__setitem__(n, r), log, "sweep")
    else:
        trained = {n: pretrain_job(j) for n, j in jobs.items()}
    rows = []
    for name, d in dirs.items():
        t = trained[name]
        log(f"[sweep] decoder_std {name}: {t['steps']} Adam steps, best validation loss {t['best_val_loss']:.3f}"
            + (" (cached)" if t["skipped"] else f" in {t['seconds']:.0f} s"))
        s = score_value(d, seed, max_steps_per_episode, log)
        row = {"decoder_std": float(name), "reconstruction_weight": 0.5 / float(name) ** 2, "adam_steps": t["steps"],
               "best_val_loss": t["best_val_loss"], "active_dims": s["representation"]["active"]["count"],
               "latent_dim": s["representation"]["latent_dim"],
               "probe_r2": {r["k"]: r["r2"] for r in (s["representation"]["probe"] or {"by_k": []})["by_k"]},
               "reconstruction": {r["k"]: r["error"] for r in s["reconstruction"]}, "val_steps": s["val_steps"]}
        if policy_timesteps > 0:
            row["policy"] = policy_value(d, seed, policy_k, policy_timesteps, episodes, progress, log)
        rows.append(row)
    write_results(rows, run_dir / "sweep")
    return rows


def results_markdown(rows: Sequence[dict[str, Any]]) -> str:
    ks_probe = sorted({k for r in rows for k in r["probe_r2"]})
    ks_rec = sorted({k for r in rows for k in r["reconstruction"]})
    has_policy = any("policy" in r for r in rows)
    head = (["decoder_std", "recon. weight", "Adam steps", "active dims"] + [f"probe R² k={k}" for k in ks_probe]
            + [f"recon. k={k}" for k in ks_rec] + (["PPO return"] if has_policy else []))
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [f"{r['decoder_std']:g}", f"{r['reconstruction_weight']:.3g}", str(r["adam_steps"]),
                 f"{r['active_dims']} / {r['latent_dim']}"]
        cells += [f"{r['probe_r2'][k]:.3f}" for k in ks_probe] + [f"{r['reconstruction'][k]:.3f}" for k in ks_rec]
        if has_policy:
            p = r.get("policy")
            cells.append(f"{p['mean_return']:.1f} ± {p['std_return']:.1f} (k={p['k']}, {p['timesteps']:,} steps)"
                         if p else "")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_results(rows: Sequence[dict[str, Any]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _write_json(out / "results.json", list(rows))
    (out / "results.md").write_text("# decoder_std sweep (validation episodes)\n\n" + results_markdown(rows))
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for r in rows:
        lab = f"std {r['decoder_std']:g}"
        ks = sorted(r["probe_r2"])
        axes[0].plot(ks, [r["probe_r2"][k] for k in ks], "o-", label=lab)
        ks = sorted(r["reconstruction"])
        axes[1].plot(ks, [r["reconstruction"][k] for k in ks], "o-", label=lab)
    x = np.array([r["decoder_std"] for r in rows])
    axes[2].plot(x, [r["active_dims"] for r in rows], "o-")
    axes[2].set_xscale("log")
    axes[0].set(xlabel="missing views k", ylabel="probe R²", title="linear probe (validation)")
    axes[1].set(xlabel="missing views k", ylabel="error of missing views", title="reconstruction (validation)")
    axes[2].set(xlabel="decoder_std", ylabel="active latent dims", title="active dimensions")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "results.png", dpi=110)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m experiments.bipedal.sweep", description=__doc__.split("\n\n")[1],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--run-dir", type=Path, required=True, help="run directory with data/trajectories.npz")
    p.add_argument("--values", type=float, nargs="+", default=[1.0, 0.3, 0.1, 0.03], help="decoder_std values")
    p.add_argument("--seed", type=int, default=0, help="pretraining (and split) seed")
    p.add_argument("--preset", action="append", default=[], help="extra config/train.yaml presets, e.g. fast")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="f2c_core.train overrides, e.g. --set max_steps=15000 --set patience=5")
    p.add_argument("--policy-timesteps", type=int, default=0, help="short PPO per value at --policy-k (0: none)")
    p.add_argument("--policy-k", type=int, default=2, help="missing views per step of the short PPO")
    p.add_argument("--episodes", type=int, default=5, help="evaluation episodes of the short PPO")
    p.add_argument("--max-steps-per-episode", type=int, default=500,
                   help="steps of each validation episode scored (0: whole episodes)")
    p.add_argument("--workers", type=int, default=1, help="values pretrained in parallel processes")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if any(v <= 0 for v in args.values):
        raise SystemExit("error: --values must be > 0")
    try:
        rows = run_sweep(args.run_dir, args.values, args.seed, args.preset, args.set, args.policy_timesteps,
                         args.policy_k, args.episodes, args.max_steps_per_episode, args.workers,
                         not args.no_progress)
    except FileNotFoundError as e:
        raise SystemExit(f"error: {e}") from None
    print(results_markdown(rows))
    print(f"[sweep] results: {Path(args.run_dir) / 'sweep' / 'results.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

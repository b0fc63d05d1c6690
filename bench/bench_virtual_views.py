"""Virtual sensors: how close the decoded reconstruction of a dead view is to its true, unseen readings.

    python bench/bench_virtual_views.py                     # each Bipedal view dead in turn, 3 episodes
    python bench/bench_virtual_views.py --episodes 5 --out bench/results/virtual_views

Each episode runs the shipped pair (``models/bipedal_f2c.pt`` + ``models/bipedal_latent_ppo.zip``) through the
belief node's logic in-process (:class:`f2c_ros.belief_core.BeliefCore`) with one view never arriving, and
compares what ``/f2c/virtual/<view>`` would carry at each tick (:class:`f2c_ros.virtual_views.VirtualViews`,
``MVSSM.reconstruct`` of the belief mean) with the simulator's true readings of that view. Baselines: the view's
training mean (the checkpoint's normalisation), and the reconstruction when the view is present. Errors are
mean absolute errors in raw units, and the same divided by the view's training std. Writes ``OUT.md``/``.json``.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
EVAL_SEED = 505000


def run(model, policy, view: str, dead: bool, seed: int, max_steps: int) -> tuple[np.ndarray, np.ndarray, int]:
    """(reconstructions [T, d], truths [T, d], return) of one episode."""
    from f2c_core.fast_step import NumpyBeliefFilter
    from f2c_ros.belief_core import BeliefCore, NumpyFilterAdapter
    from f2c_ros.virtual_views import VirtualViews
    from sim_bridges.bipedal.env import make_bipedal_env

    env = make_bipedal_env(pattern="none", seed=seed, max_episode_steps=max_steps)
    core = BeliefCore(model.views, NumpyFilterAdapter(NumpyBeliefFilter.from_model(model)), 0.015, 0.005)
    vv = VirtualViews(model, [view])
    obs, _ = env.reset(seed=seed)
    core.reset(start_ns=0)
    rec, truth, total, k, done = [], [], 0.0, 0, False
    while not done:
        t = k * 20_000_000
        for v in model.views:
            if not (dead and v.name == view):
                core.on_view(v.name, np.asarray(obs[v.name], np.float32), t, t, t)
        mean, var, _ = core.tick(t)
        rec.append(vv.reconstruct(mean, [view])[view])
        truth.append(np.asarray(obs[view], np.float32))
        action = policy.act(mean, var)
        core.on_action(action, t)
        obs, r, term, trunc, _ = env.step(action)
        total += float(r)
        k += 1
        done = bool(term or trunc)
    env.close()
    return np.array(rec), np.array(truth), total


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--max-steps", type=int, default=1600)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "virtual_views")
    args = p.parse_args(argv)

    import torch

    from f2c_core.checkpoint import load_model
    from f2c_ros.latent_policy import LatentPolicy

    torch.set_num_threads(1)
    model, _ = load_model(ROOT / "models" / "bipedal_f2c.pt")
    policy = LatentPolicy.load(ROOT / "models" / "bipedal_latent_ppo.zip")
    policy.resolve_variance(model.cfg.latent_dim)
    rows = []
    for i, v in enumerate(model.vector_views):
        std = model.obs_std[i, : v.size].numpy()
        mean = model.obs_mean[i, : v.size].numpy()
        out = {}
        for dead in (True, False):
            err, base, rets = [], [], []
            for e in range(args.episodes):
                rec, truth, ret = run(model, policy, v.name, dead, EVAL_SEED + e, args.max_steps)
                err.append(np.abs(rec - truth))
                base.append(np.abs(mean - truth))
                rets.append(ret)
            err, base = np.concatenate(err), np.concatenate(base)
            out[dead] = {"mae": float(err.mean()), "mae_std_units": float((err / std).mean()),
                         "mean_baseline_mae": float(base.mean()), "return": float(np.mean(rets))}
        rows.append({"view": v.name, "dead": out[True], "present": out[False]})
        print(f"{v.name}: dead {out[True]['mae']:.4f}, present {out[False]['mae']:.4f}, training mean "
              f"{out[True]['mean_baseline_mae']:.4f}")
    cmd = "python bench/bench_virtual_views.py " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = ["# Virtual sensors: reconstruction of a dead view against its true readings (shipped Bipedal pair)", "",
             f"`{cmd.strip()}`", "", f"{args.episodes} episodes per view (seeds {EVAL_SEED}..), mean absolute error in "
             "raw units (in units of the view's training std in brackets); contacts are probabilities against 0/1.", "",
             "| view | virtual (view dead) | reconstruction (view present) | training mean | return, view dead |",
             "|---|---:|---:|---:|---:|"]
    for r in rows:
        d, q = r["dead"], r["present"]
        lines.append(f"| {r['view']} | {d['mae']:.4f} ({d['mae_std_units']:.2f}) | {q['mae']:.4f} "
                     f"({q['mae_std_units']:.2f}) | {d['mean_baseline_mae']:.4f} | {d['return']:.1f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    args.out.with_suffix(".json").write_text(json.dumps(rows, indent=1) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

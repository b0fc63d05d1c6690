"""Consistency gating against faulty sensors: the shipped Bipedal pair with one view broken, gating off and on.

    python bench/bench_sensor_faults.py                       # lidar; stuck, bias, noise, swap; 5 episodes each
    python bench/bench_sensor_faults.py --view angles --episodes 10 --out bench/results/faults_angles

Every episode runs the belief node's own logic in-process (:class:`f2c_ros.belief_core.BeliefCore`, the
shipped ``models/bipedal_f2c.pt``; the latent policy through :class:`f2c_ros.latent_policy.LatentPolicy`, the
shipped ``models/bipedal_latent_ppo.zip``) on BipedalWalker-v3, with one view's readings replaced by a fault of
:mod:`f2c_core.faults` from the first tick on. Conditions, all on the same seeded episodes:

* ``healthy, gating off`` and ``healthy`` (gating on): every view as it is (the second counts false alarms);
* ``missing``: the view never arrives (what the product promises to survive);
* per fault: ``gating off`` (the faulty view is fused) and ``gating on`` (masked while inconsistent).

Thresholds: calibrated first on separate healthy episodes (``--calibration-episodes``, seeds disjoint from the
evaluation's) as ``--margin`` times the ``--quantile`` quantile of each view's statistic c_v
(:func:`f2c_core.view_information.prior_consistency`), or given with ``--threshold``. The goal (issue 15): with
gating, a faulty view costs no more than that view missing, within noise. Writes ``OUT.md`` (table), ``OUT.json``
and ``OUT.png`` (returns per condition).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FAULTS = {"stuck": "stuck", "bias": "bias:0.5", "noise": "noise:0.5", "swap": "swap:0,9"}
"""Default faults (lidar ranges lie in [0, 1]): frozen at the first reading, +0.5, Gaussian noise of std 0.5,
first and last ray crossed. ``--fault NAME=SPEC`` replaces them."""
EVAL_SEED = 777000
CAL_SEED = 888000


def run_episode(model, policy, seed: int, view: str, fault: str, gated: bool, missing: bool,
                thresholds: dict[str, float], max_steps: int, fault_start: int = 0, space: str = "latent",
                frozen: dict[str, float] | None = None) -> dict:
    """One episode; returns its return, length, ticks the view was gated and per-view c_v values."""
    from f2c_core.fast_step import NumpyBeliefFilter
    from f2c_core.faults import parse_fault
    from f2c_ros.belief_core import BeliefCore, NumpyFilterAdapter
    from f2c_ros.virtual_views import VirtualViews
    from sim_bridges.bipedal.env import make_bipedal_env

    env = make_bipedal_env(pattern="none", seed=seed, max_episode_steps=max_steps)
    core = BeliefCore(model.views, NumpyFilterAdapter(NumpyBeliefFilter.from_model(model)), 0.015, 0.005,
                      gate_thresholds=thresholds if gated else None, view_information=True, fault_after_s=1.0,
                      gate_space=space, predictor=VirtualViews(model, list(thresholds)).predict,
                      frozen_after_s=frozen if gated else None)
    f = parse_fault(fault)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    core.reset(start_ns=0)
    total, steps, done, cs = 0.0, 0, False, []
    while not done:
        t = steps * 20_000_000
        for v in model.views:
            if v.name == view and missing and steps >= fault_start:
                continue
            x = np.asarray(obs[v.name], np.float32)
            if v.name == view and f.active and steps >= fault_start:
                x = f.apply(x, rng)
            core.on_view(v.name, x, t, t, t)
        mean, var, _ = core.tick(t)
        cs.append(core.consistency.copy())
        action = policy.act(mean, var)
        core.on_action(action, t)
        obs, r, term, trunc, _ = env.step(action)
        total += float(r)
        steps += 1
        done = bool(term or trunc)
    env.close()
    h = core.health[view]
    return {"return": total, "steps": steps, "fault_steps": max(0, steps - fault_start), "gated": h.inconsistent_ticks,
            "faulty": h.faulty,
            "consistency": np.array(cs[1:])}


def calibrate(model, policy, episodes: int, quantile: float, margin: float, max_steps: int, space: str
              ) -> dict[str, float]:
    """Per view: margin x the quantile of its statistic (c_v or e_v) over healthy episodes (gating off)."""
    names = [v.name for v in model.views]
    huge = dict.fromkeys(names, np.inf)        # every view's statistic computed, none gated
    cs = np.concatenate([run_episode(model, policy, CAL_SEED + e, names[0], "none", True, False, huge, max_steps,
                                     space=space)["consistency"] for e in range(episodes)])
    return {n: float(margin * np.nanquantile(cs[:, i], quantile)) for i, n in enumerate(names)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--view", default="lidar", help="the view to break")
    p.add_argument("--episodes", type=int, default=5, help="evaluation episodes per condition")
    p.add_argument("--fault", action="append", default=[], metavar="NAME=SPEC",
                   help="a fault to test (f2c_core.faults), e.g. bias=bias:0.3; default: " +
                        ", ".join(f"{k}={v}" for k, v in FAULTS.items()))
    p.add_argument("--calibration-episodes", type=int, default=5)
    p.add_argument("--quantile", type=float, default=0.999)
    p.add_argument("--margin", type=float, default=2.0)
    p.add_argument("--threshold", type=float, default=None, help="the view's threshold (skips the calibration)")
    p.add_argument("--max-steps", type=int, default=1600)
    p.add_argument("--frozen-after-s", type=float, default=0.5,
                   help="mask the view once its reading has been bit-identical for this long (0 = off)")
    p.add_argument("--gate-space", choices=["latent", "observation"], default="latent",
                   help="latent: the view's posterior against the prior (c_v); observation: its reading against the "
                        "decoded prior mean (e_v)")
    p.add_argument("--fault-start", type=int, default=0,
                   help="tick from which the view is faulty (or missing); 0 = the whole episode")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "sensor_faults")
    args = p.parse_args(argv)

    import torch
    from tqdm import tqdm

    from f2c_core.checkpoint import load_model
    from f2c_ros.latent_policy import LatentPolicy

    torch.set_num_threads(1)
    model, _ = load_model(ROOT / "models" / "bipedal_f2c.pt")
    policy = LatentPolicy.load(ROOT / "models" / "bipedal_latent_ppo.zip")
    policy.resolve_variance(model.cfg.latent_dim)
    names = [v.name for v in model.views]
    if args.view not in names:
        p.error(f"--view {args.view!r}: views are {names}")
    faults = dict(FAULTS) if not args.fault else dict(x.split("=", 1) for x in args.fault)

    start = time.perf_counter()
    if args.threshold is None:
        thresholds = calibrate(model, policy, args.calibration_episodes, args.quantile, args.margin, args.max_steps,
                               args.gate_space)
    else:
        thresholds = {args.view: args.threshold}
    gate = {args.view: thresholds[args.view]}
    frozen = {args.view: args.frozen_after_s} if args.frozen_after_s > 0 else None
    conditions = [("healthy, gating off", "none", False, False), ("healthy", "none", True, False),
                  ("missing", "none", False, True)]
    for name, spec in faults.items():
        conditions += [(f"{name}, gating off", spec, False, False), (f"{name}, gating on", spec, True, False)]
    rows = {}
    bar = tqdm(total=len(conditions) * args.episodes, desc="episodes", unit="ep")
    for cname, spec, gated, missing in conditions:
        eps = []
        for e in range(args.episodes):
            eps.append(run_episode(model, policy, EVAL_SEED + e, args.view, spec, gated, missing, gate,
                                   args.max_steps, args.fault_start, args.gate_space, frozen))
            bar.update()
        rets = [r["return"] for r in eps]
        rows[cname] = {"fault": spec, "gating": gated, "missing": missing, "returns": [round(x, 2) for x in rets],
                       "mean": float(np.mean(rets)), "std": float(np.std(rets)),
                       "gated_fraction": float(sum(r["gated"] for r in eps)
                                               / max(1, sum(r["fault_steps"] for r in eps))),
                       "faulty_episodes": int(sum(r["faulty"] for r in eps))}
    bar.close()
    elapsed = time.perf_counter() - start

    missing_mean, missing_std = rows["missing"]["mean"], rows["missing"]["std"]
    lines = [f"# Consistency gating ({args.gate_space} space): `{args.view}` faulty (shipped Bipedal pair, "
             "in-process BeliefCore)", "",
             f"`python bench/bench_sensor_faults.py {' '.join(argv if argv is not None else sys.argv[1:])}`".strip(),
             "", f"{args.episodes} episodes per condition (seeds {EVAL_SEED}..), threshold of `{args.view}` "
             f"{gate[args.view]:.3f}, faulty (or missing) from tick {args.fault_start}"
             + ("" if args.threshold is not None else
                                         f" ({args.margin:g} x the {args.quantile:g} quantile of its statistic over "
                                         f"{args.calibration_episodes} healthy episodes, seeds {CAL_SEED}..)")
             + (f"; frozen-reading limit {args.frozen_after_s:g} s" if frozen else "; no frozen-reading check")
             + f"; {elapsed:.0f} s.", "",
             "| condition | fault | mean return | std | faulty ticks gated | episodes reported faulty "
             "| goal: <= missing's cost |",
             "|---|---|---:|---:|---:|---:|---|"]
    for cname, r in rows.items():
        goal = ""
        if r["gating"] and not cname.startswith("healthy"):
            goal = "met" if r["mean"] >= missing_mean - max(missing_std, r["std"]) else "NOT met"
        lines.append(f"| {cname} | `{r['fault']}` | {r['mean']:.1f} | {r['std']:.1f} "
                     f"| {100 * r['gated_fraction']:.1f} % "
                     f"| {r['faulty_episodes']}/{args.episodes} | {goal} |")
    lines += ["", "Goal column: a gated fault's mean return is at least the missing view's minus one std (the larger "
              "of the two conditions'), i.e. costs no more than the view missing, within noise.", "",
              "Thresholds calibrated for every view: " + ", ".join(f"{n} {t:.3f}" for n, t in thresholds.items())]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    args.out.with_suffix(".json").write_text(json.dumps({"view": args.view, "thresholds": thresholds,
                                                         "episodes": args.episodes, "rows": rows}, indent=1) + "\n")
    print("\n".join(lines))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4))
    names_c = list(rows)
    colors = ["tab:green" if n.startswith("healthy") else "tab:gray" if n == "missing" else
              "tab:red" if "off" in n else "tab:blue" for n in names_c]
    ax.bar(range(len(names_c)), [rows[n]["mean"] for n in names_c], yerr=[rows[n]["std"] for n in names_c],
           color=colors, capsize=3)
    ax.axhline(missing_mean, color="tab:gray", ls="--", lw=1, label=f"{args.view} missing")
    ax.set_xticks(range(len(names_c)), names_c, rotation=30, ha="right")
    ax.set_ylabel("return (mean +- std)")
    ax.set_title(f"BipedalWalker, shipped F2C pair: {args.view} faulty, consistency gating off / on")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out.with_suffix(".png"), dpi=120)
    print(f"wrote {args.out.with_suffix('.md')}, .json, .png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Late and multi-rate lidar: masking, re-filtering and holding the last value, on the shipped Bipedal pair.

    python bench/bench_late_views.py                      # rates 50/25/10 Hz x latency 0/1/2/4 ticks, 3 episodes
    python bench/bench_late_views.py --episodes 5 --out bench/results/late_views

Each episode runs the belief node's logic in-process (:class:`f2c_ros.belief_core.BeliefCore` on
``models/bipedal_f2c.pt``, the latent policy ``models/bipedal_latent_ppo.zip``) on BipedalWalker-v3 at 50 Hz
ticks, the lidar published at ``rate`` Hz (every 1, 2 or 5 ticks) and delivered ``latency`` ticks late (its
message of tick k arrives before tick k + latency is fused, as a sensor with ``latency_s`` does in lockstep).
Three ways to treat it:

* ``mask``: today's rule: present only inside its tick's window (15 ms); a late message is never fused;
* ``refilter``: ``history_s`` 0.2 s: a late message goes into its tick and the ticks since are filtered again;
* ``hold``: the window is stretched to cover the lidar's period plus its latency, so its last message counts
  at every tick until the next one arrives;
* ``hold+refilter``: both: the last message counts until the next, which also goes back into its own ticks.

Per condition: the mean return, and the belief error: RMS over ticks and latent dimensions of the belief mean
against a second filter fed every view on time along the same trajectory. Cost: the median wall time of one
tick (``BeliefCore.tick``, re-filtering included) and the share of one core it means at 50 Hz. Writes
``OUT.md``, ``OUT.json`` and ``OUT.png``.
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

TICK_NS = 20_000_000
EVAL_SEED = 606000
POLICIES = ("mask", "refilter", "hold", "hold+refilter")


def run_episode(model, policy, seed: int, every: int, latency: int, how: str, max_steps: int) -> dict:
    from f2c_core.fast_step import NumpyBeliefFilter
    from f2c_ros.belief_core import BeliefCore, NumpyFilterAdapter
    from sim_bridges.bipedal.env import make_bipedal_env

    window = 0.015
    history = 0.0
    if "refilter" in how:
        history = 0.2
    if "hold" in how:
        window = (every + latency) * TICK_NS / 1e9 + 0.005
    env = make_bipedal_env(pattern="none", seed=seed, max_episode_steps=max_steps)
    core = BeliefCore(model.views, NumpyFilterAdapter(NumpyBeliefFilter.from_model(model)), window, 0.005,
                      history_s=history)
    ref = BeliefCore(model.views, NumpyFilterAdapter(NumpyBeliefFilter.from_model(model)), 0.015, 0.005)
    obs, _ = env.reset(seed=seed)
    core.reset(start_ns=0)
    ref.reset(start_ns=0)
    pending: list[tuple[int, np.ndarray, int]] = []       # (deliver at tick, lidar values, stamp)
    total, k, done = 0.0, 0, False
    err, tick_us = [], []
    while not done:
        t = k * TICK_NS
        for v in model.views:
            x = np.asarray(obs[v.name], np.float32)
            ref.on_view(v.name, x, t, t, t)
            if v.name != "lidar":
                core.on_view(v.name, x, t, t, t)
            elif k % every == 0:
                pending.append((k + latency, x.copy(), t))
        while pending and pending[0][0] <= k:
            _, x, s = pending.pop(0)
            core.on_view("lidar", x, s, t, t)
        start = time.perf_counter_ns()
        mean, var, _ = core.tick(t)
        tick_us.append((time.perf_counter_ns() - start) / 1e3)
        rmean, _, _ = ref.tick(t)
        err.append(float(np.mean((mean - rmean) ** 2)))
        action = policy.act(mean, var)
        core.on_action(action, t)
        ref.on_action(action, t)
        obs, r, term, trunc, _ = env.step(action)
        total += float(r)
        k += 1
        done = bool(term or trunc)
    env.close()
    return {"return": total, "steps": k, "rms_error": float(np.sqrt(np.mean(err))),
            "tick_us_p50": float(np.median(tick_us)), "refiltered_steps": core.refiltered_steps}


def plot_late_views(rows: list[dict], rates: list[float], policies, png: Path, where: str = "") -> None:
    """Return (top) and belief RMS error (bottom) against the lidar latency, one column per rate, one line per
    treatment; ``rows`` as this benchmark (and ``bench_late_views_graph.py``) writes them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(rates), figsize=(4 * len(rates), 6.5), squeeze=False)
    colors = {"mask": "tab:gray", "refilter": "tab:blue", "hold": "tab:orange", "hold+refilter": "tab:green"}
    for c, rate in enumerate(rates):
        for how in policies:
            sel = [r for r in rows if r["rate_hz"] == rate and r["policy"] == how]
            lat = [r["latency_ticks"] for r in sel]
            axes[0, c].errorbar(lat, [r["mean"] for r in sel], [r["std"] for r in sel], marker="o", capsize=3,
                                color=colors[how], label=how)
            axes[1, c].plot(lat, [r["rms_error"] for r in sel], marker="o", color=colors[how], label=how)
        axes[0, c].set_title(f"lidar at {rate:g} Hz{where}")
        axes[1, c].set_xlabel("lidar latency (ticks of 20 ms)")
    axes[0, 0].set_ylabel("return")
    axes[1, 0].set_ylabel("belief RMS error vs on time")
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rates", type=float, nargs="+", default=[50.0, 25.0, 10.0], help="lidar rates (Hz)")
    p.add_argument("--latencies", type=int, nargs="+", default=[0, 1, 2, 4], help="lidar latency (ticks)")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--max-steps", type=int, default=1600)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "late_views")
    args = p.parse_args(argv)
    for r in args.rates:
        if not (0 < r <= 50 and abs(50 / r - round(50 / r)) < 1e-9):
            p.error(f"--rates: {r} Hz is not 50 Hz divided by an integer")

    import torch
    from tqdm import tqdm

    from f2c_core.checkpoint import load_model
    from f2c_ros.latent_policy import LatentPolicy

    torch.set_num_threads(1)
    model, _ = load_model(ROOT / "models" / "bipedal_f2c.pt")
    policy = LatentPolicy.load(ROOT / "models" / "bipedal_latent_ppo.zip")
    policy.resolve_variance(model.cfg.latent_dim)
    grid = [(r, lat, how) for r in args.rates for lat in args.latencies for how in POLICIES]
    rows = []
    bar = tqdm(total=len(grid) * args.episodes, desc="episodes", unit="ep")
    start = time.perf_counter()
    for rate, lat, how in grid:
        every = int(round(50 / rate))
        eps = []
        for e in range(args.episodes):
            eps.append(run_episode(model, policy, EVAL_SEED + e, every, lat, how, args.max_steps))
            bar.update()
        rets = [x["return"] for x in eps]
        tick = float(np.median([x["tick_us_p50"] for x in eps]))
        rows.append({"rate_hz": rate, "latency_ticks": lat, "policy": how, "returns": [round(x, 2) for x in rets],
                     "mean": float(np.mean(rets)), "std": float(np.std(rets)),
                     "rms_error": float(np.mean([x["rms_error"] for x in eps])), "tick_us_p50": tick,
                     "core_share_50hz": tick * 50 / 1e6,
                     "refiltered_per_tick": float(sum(x["refiltered_steps"] for x in eps)
                                                  / sum(x["steps"] for x in eps))})
    bar.close()
    elapsed = time.perf_counter() - start

    cmd = "python bench/bench_late_views.py " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = ["# Late and multi-rate lidar: mask, re-filter, hold (shipped Bipedal pair, in-process BeliefCore)", "",
             f"`{cmd.strip()}`", "", f"{args.episodes} episodes per condition (seeds {EVAL_SEED}..), {elapsed:.0f} s. "
             "Belief error: RMS of the belief mean against the filter fed every view on time, same trajectory. "
             "Tick cost: median wall time of `BeliefCore.tick` (re-filtering included), one thread.", "",
             "| lidar rate | latency (ticks) | policy | mean return | std | belief RMS error | steps re-run per tick "
             "| tick p50 (us) | core share at 50 Hz |", "|---:|---:|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['rate_hz']:g} Hz | {r['latency_ticks']} | {r['policy']} | {r['mean']:.1f} | {r['std']:.1f} "
                     f"| {r['rms_error']:.4f} | {r['refiltered_per_tick']:.2f} | {r['tick_us_p50']:.0f} "
                     f"| {100 * r['core_share_50hz']:.2f} % |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    args.out.with_suffix(".json").write_text(json.dumps({"episodes": args.episodes, "rows": rows}, indent=1) + "\n")
    print("\n".join(lines))

    plot_late_views(rows, args.rates, POLICIES, args.out.with_suffix(".png"))
    print(f"wrote {args.out.with_suffix('.md')}, .json, .png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The belief node's per-tick work in process, with and without re-filtering a late view (issue 15's cost).

:class:`f2c_ros.belief_core.BeliefCore` on the shipped Bipedal MV-SSM (``models/bipedal_f2c.pt``, the numpy filter)
runs ``--ticks`` ticks at 50 Hz with random observations, one thread, no ROS: per tick the five views arrive
(``on_view``: validated and encoded on arrival, as the node does), the tick is fused (``fuse_tick``), the action
answers it (``on_action``, which prepares the next prior) and the bookkeeping settles. Conditions:

* ``history off``: the scenario's default (no re-filtering);
* ``history on, on time``: ``history_s`` 0.2 s (each tick kept), every view on time;
* ``lidar 2 ticks late``: ``history_s`` 0.2 s, the lidar's message of tick k arriving before tick k + 2: each tick
  re-filters the 2 kept ticks since.

Prints p50 / p90 of ``fuse_tick`` (what the control loop waits for) and of the whole tick (messages included), in
microseconds, and the re-filtered steps::

    python bench/bench_refilter_step.py                 # 3000 ticks per condition, ~10 s
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy / torch load their BLAS

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

TICK_NS = 20_000_000
CONDITIONS = (("history off", 0, 0.0), ("history on, on time", 0, 0.2), ("lidar 2 ticks late", 2, 0.2))


def run(model, late_ticks: int, history_s: float, ticks: int, seed: int = 0) -> dict:
    from f2c_core.fast_step import NumpyBeliefFilter
    from f2c_ros.belief_core import BeliefCore, NumpyFilterAdapter

    core = BeliefCore(model.views, NumpyFilterAdapter(NumpyBeliefFilter.from_model(model)), 0.015, 0.005,
                      history_s=history_s)
    core.reset(start_ns=0)
    rng = np.random.default_rng(seed)
    action = np.zeros(model.action_dim, np.float32)
    pending: list[tuple[int, np.ndarray, int]] = []
    fuse_us, tick_us = [], []
    for k in range(ticks):
        t = k * TICK_NS
        start = time.perf_counter_ns()
        for v in model.views:
            x = rng.standard_normal(len(v.indices)).astype(np.float32)
            if v.name == "lidar" and late_ticks:
                pending.append((k + late_ticks, x, t))
            else:
                core.on_view(v.name, x, t, t, t)
        while pending and pending[0][0] <= k:
            _, x, stamp = pending.pop(0)
            core.on_view("lidar", x, stamp, t, t)
        fused = time.perf_counter_ns()
        core.fuse_tick(t)
        fuse_us.append((time.perf_counter_ns() - fused) / 1e3)
        core.on_action(action, t)
        core.settle()
        tick_us.append((time.perf_counter_ns() - start) / 1e3)
    return {"fuse_tick": np.array(fuse_us[100:]), "tick": np.array(tick_us[100:]),
            "refiltered_steps": core.refiltered_steps, "ticks": ticks}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, default=ROOT / "models" / "bipedal_f2c.pt", help="an MV-SSM checkpoint")
    ap.add_argument("--ticks", type=int, default=3000, help="ticks per condition (the first 100 are not timed)")
    args = ap.parse_args(argv)
    if args.ticks <= 100:
        ap.error("--ticks must be > 100")
    from f2c_core.checkpoint import load_model

    model, _ = load_model(args.model)
    print(f"{args.model.name}: {len(model.views)} views, latent {model.cfg.latent_dim}, transition "
          f"{model.cfg.transition}; {args.ticks} ticks per condition, 1 thread")
    print("| condition | fuse_tick p50 [us] | p90 | whole tick p50 [us] | p90 | steps re-run per tick |")
    print("|---|---|---|---|---|---|")
    for name, late, history in CONDITIONS:
        r = run(model, late, history, args.ticks)
        f, t = r["fuse_tick"], r["tick"]
        print(f"| {name} | {np.median(f):.1f} | {np.percentile(f, 90):.1f} | {np.median(t):.1f} | "
              f"{np.percentile(t, 90):.1f} | {r['refiltered_steps'] / r['ticks']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Late and multi-rate lidar in the live Bipedal graph (lockstep): masking, re-filtering and holding the last value.

    bash scripts/netns.sh python bench/bench_late_views_graph.py                 # 50/25/10 Hz x 0/1/2/4 ticks
    bash scripts/netns.sh python bench/bench_late_views_graph.py --episodes 3 --out bench/results/late_views_graph

The graph counterpart of ``bench/bench_late_views.py`` (which runs the belief node's logic in one process). Each
condition is one ``f2c launch config/bipedal_ros.yaml`` in lockstep on the shipped pair (``models/bipedal_f2c.pt``,
``models/bipedal_latent_ppo.zip``), recorded to a bag, with the lidar sensor at ``rate`` Hz
(``--sensor-param lidar:rate_hz:=R``) and ``latency`` ticks late (``lidar:latency_s:=L x 20 ms``: the sensor
releases its reading of tick k once the sim clock reaches tick k + L). The belief node's treatment:

* ``mask``: the scenario's rule (``window_s`` 15 ms, ``history_s`` 0): a late reading is never fused;
* ``refilter``: ``--belief-param history_s:=0.2``: a late reading goes into its own tick and the ticks since
  are filtered again;
* ``hold``: ``window_s`` stretched to the lidar's period plus its latency (+ 5 ms), so its last reading
  counts at every tick until the next one arrives;
* ``hold+refilter``: both.

A late sensor is never waited for (the belief node learns from its first late reading that it is late), so
the lockstep run does not stall; which tick a late reading first enters depends on when it arrives, so the
figures can move slightly with the machine's load (not a timing benchmark).

Per condition: the mean return over the episodes (seeds ``--seed``, ``--seed`` + 1, ...), and the belief
error: RMS over ticks and latent dimensions of the recorded belief mean against the model's filter run
offline over the bag's ground-truth observation (``/f2c/sim/observation``: every view, on time) and the
recorded actions. Writes ``OUT.md``, ``OUT.json`` and ``OUT.png``; the bags and launch logs go to
``bench/out/late_views_graph/`` (kept only with ``--keep-bags``). Run it inside the private network namespace.
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_late_views import POLICIES, plot_late_views  # noqa: E402  (bench/ on sys.path above)

TICK_S = 0.02


def belief_params(how: str, every: int, latency: int) -> list[str]:
    """``--belief-param`` arguments of one treatment (module docstring)."""
    out = []
    if "refilter" in how:
        out += ["--belief-param", "history_s:=0.2"]
    if "hold" in how:
        out += ["--belief-param", f"window_s:={(every + latency) * TICK_S + 0.005:.3f}"]
    return out


def launch(bag: Path, log: Path, episodes: int, seed: int, rate: float, latency: int, how: str,
           max_steps: int) -> str:
    every = int(round(50 / rate))
    cmd = [sys.executable, "-m", "f2c_ros.cli", "launch", str(ROOT / "config" / "bipedal_ros.yaml"),
           "--episodes", str(episodes), "--seed", str(seed), "--record", str(bag), "--no-monitor",
           "--sim-param", f"max_episode_steps:={max_steps}",
           "--sensor-param", f"lidar:rate_hz:={rate:g}", "--sensor-param", f"lidar:latency_s:={latency * TICK_S:.3f}",
           *belief_params(how, every, latency)]
    from ros_bench_common import child_env

    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=1800, env=child_env())
    log.write_text(" ".join(cmd) + "\n" + r.stdout + r.stderr)
    if r.returncode != 0:
        raise SystemExit(f"launch failed ({r.returncode}), see {log}:\n{(r.stdout + r.stderr)[-2000:]}")
    return r.stdout


def belief_error(bag: Path, model) -> tuple[float, int]:
    """(RMS of the recorded belief mean against the offline filter fed every view on time, ticks compared)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from f2c_ros.bags.bag_dataset import read_ticks
    from f2c_ros.belief_core import make_belief_filter
    from f2c_ros.scenario import load_scenario
    from f2c_ros.wire.contract import BeliefCodec
    from f2c_ros.wire.contract.observation import ObservationCodec

    scen = load_scenario(ROOT / "config" / "bipedal_ros.yaml")
    tt = read_ticks(bag, scen)
    obs_codec, bel_codec = ObservationCodec(fast=False), BeliefCodec(fast=False)
    obs, means = {}, {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in (scen.topics.observation, scen.topics.belief)]
        for conn, _, raw in reader.messages(connections=conns):
            if conn.topic == scen.topics.observation:
                x, stamp, _ = obs_codec.decode(bytes(raw))
                obs[stamp] = x
            else:
                b, stamp, _ = bel_codec.decode(bytes(raw))
                means[stamp] = np.asarray(b.mean, np.float32)
    filt = make_belief_filter(model)
    starts = {s for _, s, _ in tt.episodes}
    mask = np.ones(len(model.views), bool)
    prev = np.zeros(scen.action.size, np.float32)
    err = []
    for i, t in enumerate(tt.ticks.tolist()):
        if t in starts:
            filt.reset()
            prev = np.zeros_like(prev)
        x = obs[t]
        views = {v.name: x[list(v.indices)] for v in model.views}
        mean, _ = filt.step_views(prev, views, mask)
        if t in means:
            err.append(float(np.mean((means[t] - np.asarray(mean, np.float32)) ** 2)))
        prev = np.clip(tt.actions[i], -1.0, 1.0)
    return float(np.sqrt(np.mean(err))), len(err)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rates", type=float, nargs="+", default=[50.0, 25.0, 10.0], help="lidar rates (Hz)")
    p.add_argument("--latencies", type=int, nargs="+", default=[0, 1, 2, 4], help="lidar latency (ticks)")
    p.add_argument("--policies", nargs="+", default=list(POLICIES), choices=POLICIES)
    p.add_argument("--episodes", type=int, default=3, help="episodes per condition (one launch)")
    p.add_argument("--seed", type=int, default=606000, help="episode k is reset with seed + k")
    p.add_argument("--max-steps", type=int, default=1600)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "late_views_graph")
    p.add_argument("--work-dir", type=Path, default=ROOT / "bench" / "out" / "late_views_graph")
    p.add_argument("--keep-bags", action="store_true", help="keep each condition's bag under --work-dir")
    p.add_argument("--fresh", action="store_true",
                   help="run every condition again (default: a condition whose result WORK_DIR/NAME.json exists "
                        "with the same episodes, seed and steps is reused, so an interrupted run resumes)")
    args = p.parse_args(argv)
    for r in args.rates:
        if not (0 < r <= 50 and abs(50 / r - round(50 / r)) < 1e-9):
            p.error(f"--rates: {r} Hz is not 50 Hz divided by an integer")

    import torch
    from ros_bench_common import require_private_netns
    from tqdm import tqdm

    from f2c_core.checkpoint import load_model

    require_private_netns("bench/bench_late_views_graph.py")
    torch.set_num_threads(1)
    model, _ = load_model(ROOT / "models" / "bipedal_f2c.pt")
    args.work_dir.mkdir(parents=True, exist_ok=True)
    grid = [(r, lat, how) for r in args.rates for lat in args.latencies for how in args.policies]
    rows = []
    start = time.perf_counter()
    for rate, lat, how in tqdm(grid, desc="conditions", unit="launch"):
        name = f"r{rate:g}_l{lat}_{how.replace('+', '_')}"
        done = args.work_dir / f"{name}.json"
        key = {"episodes": args.episodes, "seed": args.seed, "max_steps": args.max_steps}
        if done.exists() and not args.fresh:
            row = json.loads(done.read_text())
            if row.get("key") == key:
                rows.append(row)
                continue
        bag = args.work_dir / name
        shutil.rmtree(bag, ignore_errors=True)
        t_launch = time.perf_counter()
        out = launch(bag, args.work_dir / f"{name}.log", args.episodes, args.seed, rate, lat, how, args.max_steps)
        wall = time.perf_counter() - t_launch
        rets = [float(m) for m in re.findall(r"f2c-sim: episode \d+ return (-?[\d.]+) steps", out)]
        if len(rets) != args.episodes:
            raise SystemExit(f"{name}: {len(rets)} episode returns in the launch output, expected {args.episodes}")
        rms, n = belief_error(bag, model)
        late = re.search(r"lidar: received \d+, accepted \d+, missing ticks (\d+)", out)
        refil = re.search(r"re-filtering: \d+ re-filters, (\d+) steps re-run", out)
        waits = re.search(r"f2c-belief: \d+ ticks, \d+ resets, (\d+) wait timeouts", out)
        rows.append({"key": key, "wall_s": round(wall, 1), "wait_timeouts": int(waits.group(1)) if waits else None,
                     "rate_hz": rate, "latency_ticks": lat, "policy": how, "returns": [round(x, 2) for x in rets],
                     "mean": float(np.mean(rets)), "std": float(np.std(rets)), "rms_error": rms, "ticks": n,
                     "lidar_missing_ticks": int(late.group(1)) if late else None,
                     "refiltered_steps": int(refil.group(1)) if refil else None})
        done.write_text(json.dumps(rows[-1]))
        if not args.keep_bags:
            shutil.rmtree(bag, ignore_errors=True)
    elapsed = time.perf_counter() - start

    cmd = "bash scripts/netns.sh python bench/bench_late_views_graph.py " + " ".join(
        argv if argv is not None else sys.argv[1:])
    lines = ["# Late and multi-rate lidar in the lockstep Bipedal graph: mask, re-filter, hold (shipped pair)", "",
             f"`{cmd.strip()}`", "",
             f"One `f2c launch` of {args.episodes} episodes per condition (seeds {args.seed}..), "
             f"{sum(r['wall_s'] for r in rows):.0f} s of launches ({elapsed:.0f} s in this invocation). "
             "Belief error: RMS of the recorded belief mean against the model's filter run offline over the "
             "bag's ground-truth observation (every view on time) and the recorded actions.", "",
             "| lidar rate | latency (ticks) | policy | mean return | std | belief RMS error | lidar missing ticks "
             "| steps re-run | wait timeouts | launch s |", "|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['rate_hz']:g} Hz | {r['latency_ticks']} | {r['policy']} | {r['mean']:.1f} | {r['std']:.1f} "
                     f"| {r['rms_error']:.4f} | {r['lidar_missing_ticks']} | {r['refiltered_steps'] or 0} "
                     f"| {r['wait_timeouts']} | {r['wall_s']:.0f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    args.out.with_suffix(".json").write_text(json.dumps({"episodes": args.episodes, "seed": args.seed,
                                                          "rows": rows}, indent=1) + "\n")
    print("\n".join(lines))

    plot_late_views(rows, args.rates, args.policies, args.out.with_suffix(".png"), " (graph, lockstep)")
    print(f"wrote {args.out.with_suffix('.md')}, .json, .png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

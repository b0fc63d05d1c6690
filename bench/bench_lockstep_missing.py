"""Lockstep episode with every view against the same episode under a missing-view pattern (issue 11).

    bash scripts/netns.sh python bench/bench_lockstep_missing.py                   # seed 1000, random_k:2
    bash scripts/netns.sh python bench/bench_lockstep_missing.py --seed 7 --steps 200 --pattern random_k:1

Runs ``f2c launch SCENARIO --episodes 1 --seed SEED`` twice (the whole graph in separate processes: simulator
in lockstep, five sensors, belief node, policy node), once with every view and once with ``--pattern``, and
prints for both: ticks (the simulator's), episode seconds (wall time from the simulator's "lockstep at" line
to its episode-end line, as the launcher relays them; start-up and discovery excluded), the belief node's
wait timeouts and step latency p50, the skips the sensors announced, and the ratio of the two episode times.
Under a pattern the sensors announce the ticks they skip on the scenario's ``skipped`` topic, so the belief
node should not wait ``wait_s`` at any tick (0 timeouts) and the ratio should stay near 1 (issue 11 asks for
<= 1.3; before the announcements: 1,447 timeouts and a ratio near 7). Results also go to
``bench/out/lockstep_missing.json``. Numbers depend on the machine and its load (printed with them).
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from ros_bench_common import (  # noqa: E402
    OUT_DIR,
    ROOT,
    child_env,
    machine_info,
    print_table,
    require_private_netns,
    run_main,
    save_json,
)

PROG = "bench/bench_lockstep_missing.py"
_BELIEF = re.compile(r"f2c-belief: (\d+) ticks, \d+ resets, (\d+) wait timeouts, (\d+) preempted.*?step latency "
                     r"p50 (\d+) us")
_SIM = re.compile(r"f2c-sim: 1 episodes, returns \[(-?[\d.]+)\].*?; ticks (\d+), answered (\d+), timeouts (\d+)")
_SKIPS = re.compile(r"^\[belief\]\s+(\w+): received \d+, accepted \d+, missing ticks (\d+), announced skips (\d+)")


def run_episode(args: argparse.Namespace, pattern: str | None, log: Path) -> dict[str, Any]:
    """One ``f2c launch`` episode; the numbers parsed from its output (lines timestamped as they arrive), which
    is written to ``log``."""
    cmd = [sys.executable, "-m", "f2c_ros.cli", "launch", str(args.scenario), "--episodes", "1", "--seed",
           str(args.seed), "--no-monitor", "--mode", "lockstep"]
    if args.steps:
        cmd += ["--sim-param", f"max_episode_steps:={args.steps}"]
    if args.model:
        cmd += ["--model", args.model]
    if args.policy:
        cmd += ["--policy", args.policy]
    if pattern:
        cmd += ["--pattern", pattern]
    lines: list[tuple[float, str]] = []
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=child_env(),
                            cwd=ROOT)
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append((time.monotonic(), line.rstrip("\n")))
        rc = proc.wait(timeout=args.timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = "\n".join(line for _, line in lines)
    log.parent.mkdir(parents=True, exist_ok=True)
    log.write_text(text + "\n")
    if rc != 0:
        raise SystemExit(f"{PROG}: f2c launch exited with {rc}:\n{text[-3000:]}")
    start = next((t for t, line in lines if line.startswith("[sim]") and "lockstep at" in line), None)
    end = next((t for t, line in lines if line.startswith("[sim]") and re.search(r"episode 0 return", line)), None)
    b, s = _BELIEF.search(text), _SIM.search(text)
    if start is None or end is None or b is None or s is None:
        raise SystemExit(f"{PROG}: could not read the run's summary lines:\n{text[-3000:]}")
    skips = {m.group(1): int(m.group(3)) for m in map(_SKIPS.match, text.splitlines()) if m}
    for line in text.splitlines():
        if "fused after wait_s" in line or "no action for tick" in line:
            print(f"  ({pattern or 'all views'}) {line}", flush=True)
    return {"pattern": pattern or "none", "log": str(log), "ticks": int(s.group(2)), "seconds": end - start,
            "return": float(s.group(1)), "belief_ticks": int(b.group(1)), "wait_timeouts": int(b.group(2)),
            "preempted": int(b.group(3)), "step_p50_us": int(b.group(4)), "sim_action_timeouts": int(s.group(4)),
            "announced_skips": sum(skips.values())}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default=str(ROOT / "config" / "bipedal_ros.yaml"))
    p.add_argument("--seed", type=int, default=1000, help="simulator seed = the pattern's seed (default 1000)")
    p.add_argument("--pattern", default="random_k:2", help="missing-view pattern of the second run")
    p.add_argument("--steps", type=int, default=0, help="max_episode_steps (0 = the scenario's)")
    p.add_argument("--model", help="MV-SSM checkpoint (default: the scenario's)")
    p.add_argument("--policy", help="latent policy (default: the scenario's)")
    p.add_argument("--repeats", type=int, default=3, help="pairs of runs (all views, then the pattern), alternating, "
                                                          "so that a change in the machine's load hits both; the "
                                                          "ratio reported is the median of the pairs' ratios")
    p.add_argument("--timeout", type=float, default=600.0, help="wall seconds allowed per run")
    p.add_argument("--out", default=str(OUT_DIR / "lockstep_missing.json"))
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    require_private_netns(PROG)
    machine = machine_info()
    runs, pairs = [], []
    for k in range(max(1, args.repeats)):
        out = Path(args.out).with_suffix("")
        pair = [run_episode(args, None, Path(f"{out}_{k}_all.log")),
                run_episode(args, args.pattern, Path(f"{out}_{k}_pattern.log"))]
        for r in pair:
            r["pair"] = k
        runs += pair
        pairs.append((pair[1]["seconds"] / pair[0]["seconds"],
                      (pair[1]["seconds"] / pair[1]["ticks"]) / (pair[0]["seconds"] / pair[0]["ticks"])))
    ratio = float(np.median([p[0] for p in pairs]))
    per_tick = float(np.median([p[1] for p in pairs]))
    machine["loadavg_after"] = machine_info()["loadavg"]
    print(f"lockstep episode, seed {args.seed}; machine: {machine}")
    print_table(["pair", "pattern", "ticks", "episode s", "ticks/s", "wait timeouts", "belief step p50 us",
                 "announced skips", "return"],
                [[r["pair"], r["pattern"], r["ticks"], f"{r['seconds']:.2f}", f"{r['ticks'] / r['seconds']:.0f}",
                  r["wait_timeouts"], r["step_p50_us"], r["announced_skips"], f"{r['return']:.3f}"] for r in runs])
    print(f"time ratio {args.pattern} / all views: median {ratio:.2f} over {len(pairs)} pair(s) "
          f"{[round(p[0], 2) for p in pairs]} (issue 11: <= 1.3); per tick: median {per_tick:.2f}")
    save_json(Path(args.out), {"machine": machine, "seed": args.seed, "runs": runs, "ratio": ratio,
                               "ratio_per_tick": per_tick, "pairs": pairs})
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main, PROG))

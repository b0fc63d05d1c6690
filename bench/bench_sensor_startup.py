"""Start-up cost of a sensor process: import ``f2c_ros.nodes.sensor`` and build its :class:`SensorCore` with a masked
pattern (``random_k:2``, which draws lockstep masks), in a fresh interpreter, ``--repeats`` times.

Reports the median wall time and which heavy modules the process ended up importing (torch, gymnasium,
stable_baselines3). ``--ref GITREF`` measures that commit the same way in the same run (from a temporary
``git worktree``), so before/after figures come from one sitting:

    python bench/bench_sensor_startup.py --repeats 7 --ref HEAD~1
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HEAVY = ("torch", "gymnasium", "stable_baselines3", "Box2D")
PROBE = """
import json, sys, time
t = time.perf_counter()
from f2c_ros.scenario import load_scenario
from f2c_ros.nodes.sensor import SensorCore
scen = load_scenario()
spec = next(iter(scen.sensors.values()))
core = SensorCore(spec, scen.tick_hz, 0, scen.view_names, pattern="random_k:2", pattern_seed=1)
core.counters
print(json.dumps({"s": time.perf_counter() - t, "heavy": [m for m in %r if m in sys.modules]}))
"""


def measure(tree: Path, repeats: int) -> tuple[list[float], list[str]]:
    times, heavy = [], []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", PROBE % (HEAVY,)], cwd=tree, capture_output=True, text=True,
                             check=True, env={**os.environ, "PYTHONPATH": str(tree)})
        res = json.loads(out.stdout.strip().splitlines()[-1])
        times.append(res["s"])
        heavy = res["heavy"]
    return times, heavy


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=7, help="fresh interpreters per tree (default 7)")
    p.add_argument("--ref", help="also measure this git ref (e.g. HEAD~1) in a temporary worktree")
    args = p.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        trees = [("working tree", ROOT)]
        if args.ref:
            wt = Path(tmp) / "ref"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(wt), args.ref],
                           check=True)
            trees.insert(0, (args.ref, wt))
        try:
            for name, tree in trees:
                times, heavy = measure(tree, args.repeats)
                rows.append((name, statistics.median(times), min(times), heavy))
        finally:
            if args.ref:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(Path(tmp) / "ref")],
                               check=False)
    print(f"sensor start-up (import f2c_ros.nodes.sensor + SensorCore with pattern random_k:2), "
          f"{args.repeats} runs each")
    print(f"{'tree':<14} {'median s':>9} {'min s':>7}  heavy modules imported")
    for name, med, lo, heavy in rows:
        print(f"{name:<14} {med:>9.3f} {lo:>7.3f}  {', '.join(heavy) or '-'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

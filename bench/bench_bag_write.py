"""Cost of ``BagWriter.write`` per message (no ROS graph): what the recorder's subscription callback pays.

    source scripts/env.sh && python bench/bench_bag_write.py                # 200,000 messages x 7 repeats
    source scripts/env.sh && python bench/bench_bag_write.py --msg belief   # the belief node's f2c_msgs/Belief

Writes ``--messages`` messages of ``--size`` bytes (a Float32MultiArray of 8 floats is 64 bytes of CDR) to one
topic through its handle (``--msg belief``: the belief node's ``f2c_msgs/Belief`` bytes, D = 24 over the 5
Bipedal views, from its CdrTemplate; the topic's schema is the definition found under the ament index), as
``f2c_ros.bags.recorder`` does (``bag.write(handle, now_ns, data)``), with the default chunk size (checkpoints when a
chunk is full are included; the flush-interval ones, which the recorder's spin loop triggers, are not). Prints
the median and best microseconds per message over ``--repeats`` runs and the longest checkpoint. Imports
``f2c_ros`` from the repository this file is in, so a copy of an older checkout measures that checkout's writer.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from f2c_ros.bags.bag_writer import BagWriter  # noqa: E402


def belief_bytes() -> bytes:
    """One belief message as the belief node publishes it (its codec's template, BeliefCodec: D = 24, the 5 Bipedal
    views)."""
    import numpy as np

    from f2c_ros.scenario import load_scenario
    from f2c_ros.wire.contract import BeliefCodec

    scen = load_scenario()
    tpl = BeliefCodec(24, scen.view_names, scen.name).template
    assert tpl is not None
    return tpl.encode_fields(1_000_000_000, 50, 0, np.zeros(24, np.float32), np.ones(24), np.ones(5, bool))


MESSAGES = {"floats8": ("/floats", "std_msgs/msg/Float32MultiArray"), "belief": ("/f2c/belief", "f2c_msgs/msg/Belief")}


def run_once(root: Path, n: int, data: bytes, k: int, msg: str = "floats8") -> tuple[float, float, int]:
    """(us per message, longest checkpoint in ms, checkpoints) for one bag of ``n`` messages."""
    bag = BagWriter(root / f"bag{k}", flush_interval_s=3600.0).open()
    handle = bag.add_topic(*MESSAGES[msg])
    write = bag.write
    t_ns = 1_000_000_000
    start = time.perf_counter()
    for i in range(n):
        write(handle, t_ns + i, data)
    elapsed = time.perf_counter() - start
    bag.close()
    return elapsed / n * 1e6, bag.checkpoint_max_s * 1e3, bag.checkpoints


def main() -> int:
    p = argparse.ArgumentParser(prog="bench/bench_bag_write.py", description=__doc__.splitlines()[0])
    p.add_argument("--messages", type=int, default=200_000, help="messages per run (default 200000)")
    p.add_argument("--size", type=int, default=64, help="bytes per message (default 64; floats8 only)")
    p.add_argument("--msg", choices=sorted(MESSAGES), default="floats8",
                   help="floats8: --size zero bytes on a Float32MultiArray topic (default); belief: f2c_msgs/Belief")
    p.add_argument("--repeats", type=int, default=7, help="runs (default 7)")
    args = p.parse_args()
    data = belief_bytes() if args.msg == "belief" else bytes(args.size)
    with tempfile.TemporaryDirectory() as tmp:
        runs = [run_once(Path(tmp), args.messages, data, k, args.msg) for k in range(args.repeats)]
    per_msg = [r[0] for r in runs]
    print(f"BagWriter.write, {args.messages} x {len(data)} B ({MESSAGES[args.msg][1]}), {args.repeats} runs: "
          f"median {statistics.median(per_msg):.3f} us/msg, best {min(per_msg):.3f} us/msg; "
          f"longest checkpoint {max(r[1] for r in runs):.2f} ms "
          f"({runs[0][2]} checkpoints per run)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

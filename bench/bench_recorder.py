"""Zero-loss capacity of the F2C recorder (``python -m f2c_ros.bags.recorder``) vs a bare raw subscriber, and 3 cameras.

Run inside the private network namespace (every process here starts rclpy)::

    bash scripts/netns.sh python bench/bench_recorder.py                          # defaults: ~2.5-3 min
    bash scripts/netns.sh python bench/bench_recorder.py --rates 5000 --duration 3 --camera-duration 5

(a) Small messages: a publisher process sends ``std_msgs/Float32MultiArray`` (8 floats; ``--msg jointstate`` for
    a 5-joint JointState, ``viewstate`` for an ``f2c_msgs/ViewState`` of 8 floats, ``belief`` for the belief node's
    ``f2c_msgs/Belief``, D = 24 over 5 views: the recorder embeds their definitions from the ament index) at a
    given rate for ``--duration`` s, reliable QoS (keep-last ``--pub-depth``), once
    its subscriber matched, and waits until every message was acknowledged. The subscriber is either the
    recorder (``--topics`` that one topic, its default ``--qos-depth``, ``--executor``) or, in the same run, a
    bare raw subscriber (``create_subscription(..., raw=True)``, reliable keep-last = the recorder's default
    depth, the same executor, a callback that only counts). Each rate in ``--rates`` (default 1k, 2k, 5k, 7k,
    10k, 15k msgs/s) is tried with both, one after the other (order alternating). Loss = published - recorded
    (the bag read back with rosbags' AnyReader) or - counted. The highest zero-loss rate of each is the highest
    tested rate below which (inclusive) every rate lost nothing; the ratio recorder / raw has the goal >= 0.8;
    the result at 5,000 msgs/s is reported on its own. A rate the publisher could not reach (achieved < 95 % of
    the target, possible on a busy machine) is flagged.
(b) Cameras: ``--cameras`` publisher processes of ``sensor_msgs/Image`` 84x84 rgb8 at ``--camera-rate`` Hz each,
    reliable, for ``--camera-duration`` s, all recorded by one recorder: the loss must be zero.

Prints tables and writes ``bench/out/recorder.json`` and ``bench/out/recorder.png``; child logs go to
``bench/out/logs_recorder/`` (bags to a temporary folder, kept with ``--keep-bags``).
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from ros_bench_common import (  # noqa: E402
    OUT_DIR,
    Child,
    Children,
    fmt,
    install_stop_signals,
    machine_info,
    print_table,
    require_private_netns,
    run_main,
    save_json,
)

PROG = "bench/bench_recorder.py"
COMMON = str(Path(__file__).resolve().parent / "ros_bench_common.py")
DEFAULT_RATES = [1000, 2000, 5000, 7000, 10000, 15000]
TARGET_RATIO = 0.8
KEY_RATE = 5000
MSG_TYPES = {"floats8": "std_msgs/msg/Float32MultiArray", "jointstate": "sensor_msgs/msg/JointState",
             "viewstate": "f2c_msgs/msg/ViewState", "belief": "f2c_msgs/msg/Belief", "image84": "sensor_msgs/msg/Image"}


def build_parser() -> argparse.ArgumentParser:
    """Command line."""
    from f2c_ros.bags.recorder import DEFAULT_QOS_DEPTH

    p = argparse.ArgumentParser(
        prog=PROG, formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Zero-loss rate of the F2C recorder vs a bare raw rclpy subscriber (reliable QoS, small "
                    "messages), and 3 cameras (84x84 rgb8 at 50 Hz each) recorded without loss. Run inside: "
                    "bash scripts/netns.sh python " + PROG,
        epilog="Defaults take about 2.5-3 minutes (12 trials of ~10 s + the cameras).\n"
               "examples:\n"
               f"  bash scripts/netns.sh python {PROG}\n"
               f"  bash scripts/netns.sh python {PROG} --executor single --rates 1000 2000 5000\n"
               f"  bash scripts/netns.sh python {PROG} --rates 5000 --duration 3 --camera-duration 5   # quick check")
    p.add_argument("--executor", choices=["events", "single"], default="events",
                   help="rclpy executor of the recorder and the raw subscriber (default events)")
    p.add_argument("--rates", type=int, nargs="+", default=DEFAULT_RATES, metavar="MSGS_PER_S",
                   help=f"publication rates to try (default {' '.join(map(str, DEFAULT_RATES))})")
    p.add_argument("--duration", type=float, default=5.0, help="seconds of publishing per rate and subscriber "
                                                               "(default 5)")
    p.add_argument("--msg", choices=["floats8", "jointstate", "viewstate", "belief"], default="floats8",
                   help="small message: Float32MultiArray of 8 floats (default), a 5-joint JointState, an f2c_msgs "
                        "ViewState of 8 floats or an f2c_msgs Belief (D = 24, 5 views)")
    p.add_argument("--qos-depth", type=int, default=DEFAULT_QOS_DEPTH,
                   help=f"keep-last depth of the recorder's and the raw subscriber's reliable subscriptions "
                        f"(default {DEFAULT_QOS_DEPTH}, the recorder's default)")
    p.add_argument("--pub-depth", type=int, default=1000,
                   help="keep-last depth of the publishers' reliable QoS (default 1000)")
    p.add_argument("--stop-after-loss", action="store_true",
                   help="skip the higher rates once both subscribers lost messages at a rate")
    p.add_argument("--refine", type=int, default=0, metavar="K",
                   help="after the sweep, K bisection trials per subscriber between its highest zero-loss rate and "
                        "the first rate that lost (default 0: the grid of --rates only)")
    p.add_argument("--cameras", type=int, default=3, help="camera publisher processes (default 3)")
    p.add_argument("--camera-rate", type=float, default=50.0, help="frames per second per camera (default 50)")
    p.add_argument("--camera-duration", type=float, default=20.0, help="seconds of camera publishing (default 20)")
    p.add_argument("--skip-rates", action="store_true", help="skip part (a)")
    p.add_argument("--skip-cameras", action="store_true", help="skip part (b)")
    p.add_argument("--match-timeout", type=float, default=30.0,
                   help="seconds a publisher waits for its subscriber to match (default 30)")
    p.add_argument("--out-dir", type=Path, default=OUT_DIR, help="where the JSON, PNG and logs go (bench/out)")
    p.add_argument("--keep-bags", action="store_true", help="keep the bags (under --out-dir/bags_recorder/)")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG")
    return p


# ---------------------------------------------------------------------------------------------- trials
def count_bag(bag: Path) -> dict[str, int]:
    """Messages per topic in a rosbag2 directory, read back with rosbags' AnyReader (no deserialization)."""
    from rosbags.highlevel import AnyReader

    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for conn, _t, _raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def wait_output(child: Child, text: str, timeout: float) -> None:
    """Wait until ``child`` printed ``text`` (its log), or raise with its output."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in child.output():
            return
        if not child.alive():
            break
        time.sleep(0.05)
    raise RuntimeError(f"{child.name} did not print {text!r} within {timeout} s:\n{child.tail()}")


def parse_published(line: str) -> dict[str, Any]:
    """``PUBLISHED <n> <seconds> <rate> <acked>`` -> dict."""
    _, n, secs, rate, acked = line.split()
    return {"published": int(n), "seconds": float(secs), "achieved_rate": float(rate), "acked": acked == "1"}


def start_publisher(children: Children, name: str, topic: str, msg: str, rate: float, duration: float,
                    args: argparse.Namespace) -> Child:
    """A ``rate-pub`` child (see ros_bench_common.py)."""
    return children.start(name, [COMMON, "rate-pub", "--topic", topic, "--msg", msg, "--rate", str(rate),
                                 "--duration", str(duration), "--depth", str(args.pub_depth),
                                 "--wait", str(args.match_timeout)], pipe=True)


def start_recorder(children: Children, name: str, bag: Path, topics: Sequence[str], args: argparse.Namespace) -> Child:
    """The product recorder, ``python -m f2c_ros.bags.recorder -o BAG --topics ...``."""
    rec = children.start(name, ["-m", "f2c_ros.bags.recorder", "-o", str(bag), "--topics", *topics,
                                "--qos-depth", str(args.qos_depth), "--executor", args.executor])
    return rec


def publisher_timeout(args: argparse.Namespace, duration: float) -> float:
    """How long to wait for a publisher's PUBLISHED line."""
    return args.match_timeout + duration * 3 + 30


def trial(kind: str, rate: int, args: argparse.Namespace, log_dir: Path, bag_root: Path) -> dict[str, Any]:
    """One rate with one subscriber (``recorder`` or ``raw``): published, received, loss."""
    topic = f"/bench/rec/{kind}_{rate}"
    tag = f"{kind}_{rate}"
    result: dict[str, Any] = {"kind": kind, "rate": rate, "topic": topic}
    with Children(log_dir) as children:
        if kind == "recorder":
            bag = bag_root / f"rate_{rate}"
            sub = start_recorder(children, f"recorder_{rate}", bag, [topic], args)
        else:
            sub = children.start(f"raw_{rate}", [COMMON, "raw-count", "--topic", topic, "--type", MSG_TYPES[args.msg],
                                                 "--depth", str(args.qos_depth), "--executor", args.executor],
                                 pipe=True)
        pub = start_publisher(children, f"pub_{tag}", topic, args.msg, rate, args.duration, args)
        line = pub.expect("PUBLISHED", timeout=publisher_timeout(args, args.duration))
        result.update(parse_published(line))
        time.sleep(0.5)
        pub.stop()
        sub.stop(timeout=30)
        if kind == "recorder":
            result["received"] = count_bag(bag).get(topic, 0)
        else:
            lines = [x for x in sub.output().splitlines() if x.startswith("RECEIVED")]
            if not lines:
                raise RuntimeError(f"raw subscriber printed no count:\n{sub.tail()}")
            result["received"] = int(lines[-1].split()[1])
    result["lost"] = result["published"] - result["received"]
    result["publisher_kept_up"] = result["achieved_rate"] >= 0.95 * rate
    return result


def camera_trial(args: argparse.Namespace, log_dir: Path, bag_root: Path) -> dict[str, Any]:
    """``--cameras`` Image publishers at ``--camera-rate`` Hz, one recorder; counts per camera."""
    topics = [f"/bench/cam/camera{i}/image_raw" for i in range(args.cameras)]
    bag = bag_root / "cameras"
    with Children(log_dir) as children:
        rec = start_recorder(children, "recorder_cameras", bag, topics, args)
        pubs = [start_publisher(children, f"camera{i}", t, "image84", args.camera_rate, args.camera_duration, args)
                for i, t in enumerate(topics)]
        published = [parse_published(p.expect("PUBLISHED", timeout=publisher_timeout(args, args.camera_duration)))
                     for p in pubs]
        time.sleep(0.5)
        for p in pubs:
            p.stop()
        rec.stop(timeout=30)
        wait_output(rec, "recorded", 5)
    counts = count_bag(bag)
    cams = []
    for t, pb in zip(topics, published):
        cams.append({"topic": t, **pb, "received": counts.get(t, 0), "lost": pb["published"] - counts.get(t, 0)})
    return {"cameras": cams, "published": sum(c["published"] for c in cams),
            "received": sum(c["received"] for c in cams), "lost": sum(c["lost"] for c in cams),
            "rate_hz_each": args.camera_rate, "duration_s": args.camera_duration}


def highest_zero_loss(results: Sequence[dict[str, Any]]) -> int | None:
    """The highest tested rate such that it and every lower tested rate lost nothing (None if the lowest lost)."""
    best = None
    for r in sorted(results, key=lambda r: r["rate"]):
        if r["lost"] != 0:
            break
        best = r["rate"]
    return best


# ---------------------------------------------------------------------------------------------- plot
def plot(path: Path, rates: Sequence[dict[str, Any]], cams: dict[str, Any] | None, title: str) -> None:
    """Delivered fraction vs rate (recorder, raw) and the camera counts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    if cams:
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [3, 2]})
    else:
        fig, ax0 = plt.subplots(1, 1, figsize=(7.5, 4.5))
        axes = [ax0]
    ax = axes[0]
    for kind, color, label in (("recorder", "C0", "f2c recorder"), ("raw", "C1", "bare raw subscriber")):
        rs = sorted((r for r in rates if r["kind"] == kind), key=lambda r: r["rate"])
        if not rs:
            continue
        x = [r["rate"] for r in rs]
        y = [100.0 * r["received"] / max(r["published"], 1) for r in rs]
        ax.plot(x, y, "o-", color=color, label=label)
        for r, yy in zip(rs, y):
            if r["lost"]:
                ax.annotate(f"-{r['lost']}", (r["rate"], yy), textcoords="offset points", xytext=(4, -12),
                            fontsize=7, color=color)
    tested = [r["rate"] for r in rates]
    if tested and min(tested) <= KEY_RATE <= max(tested):
        ax.axvline(KEY_RATE, color="k", ls=":", lw=1)
    ax.set_xscale("log")
    ax.set_xticks(sorted({r["rate"] for r in rates}))
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _p: f"{v / 1000:g}k"))
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("publication rate [msgs/s] (reliable, keep-last)")
    ax.set_ylabel("delivered [% of published]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if cams:
        ax = axes[1]
        names = [c["topic"].split("/")[-2] for c in cams["cameras"]]
        xs = np.arange(len(names))
        ax.bar(xs - 0.2, [c["published"] for c in cams["cameras"]], 0.4, label="published")
        ax.bar(xs + 0.2, [c["received"] for c in cams["cameras"]], 0.4, label="recorded")
        ax.set_ylim(0, 1.25 * max([c["published"] for c in cams["cameras"]] + [1]))
        ax.set_xticks(xs, names)
        ax.set_ylabel("messages")
        ax.set_title(f"84x84 rgb8 at {cams['rate_hz_each']:g} Hz each, {cams['duration_s']:g} s: lost {cams['lost']}",
                     fontsize=9)
        ax.legend(fontsize=8, loc="upper right", ncol=2)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------- main
def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; returns 0 (goals are reported, not enforced), 1 when a trial failed to run."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.duration <= 0 or args.camera_duration <= 0 or min(args.rates) <= 0 or args.qos_depth < 1:
        parser.error("--duration, --camera-duration, --rates and --qos-depth must be positive")
    require_private_netns(PROG)
    install_stop_signals()
    log_dir = args.out_dir / "logs_recorder"
    if args.keep_bags:
        bag_root = args.out_dir / "bags_recorder" / time.strftime("%Y%m%d_%H%M%S")
        bag_root.mkdir(parents=True, exist_ok=True)
        tmp = None
    else:
        tmp = tempfile.TemporaryDirectory(prefix="bench_recorder_")
        bag_root = Path(tmp.name)
    info_start = machine_info()
    print(f"{PROG}: executor {args.executor}, {args.msg}, reliable, subscriber depth {args.qos_depth}, publisher depth "
          f"{args.pub_depth}; load average {info_start['loadavg']} on {info_start['cpus']} CPUs", flush=True)
    rates: list[dict[str, Any]] = []
    cams = None
    failed = False
    try:
        if not args.skip_rates:
            for i, rate in enumerate(sorted(set(args.rates))):
                order = ("recorder", "raw") if i % 2 == 0 else ("raw", "recorder")
                for kind in order:
                    try:
                        r = trial(kind, rate, args, log_dir, bag_root)
                    except RuntimeError as err:
                        print(f"  {kind} at {rate} msgs/s failed: {err}", flush=True)
                        failed = True
                        continue
                    rates.append(r)
                    print(f"  {kind:>8} {rate:>6} msgs/s: published {r['published']} (achieved "
                          f"{r['achieved_rate']:.0f}/s{'' if r['acked'] else ', NOT all acked'}), received "
                          f"{r['received']}, lost {r['lost']}", flush=True)
                at_rate = [r for r in rates if r["rate"] == rate]
                if args.stop_after_loss and len(at_rate) == 2 and all(r["lost"] for r in at_rate):
                    print(f"  both subscribers lost messages at {rate} msgs/s: skipping the higher rates", flush=True)
                    break
        for kind in ("recorder", "raw") if args.refine > 0 else ():
            for _ in range(args.refine):
                mine = sorted((r for r in rates if r["kind"] == kind), key=lambda r: r["rate"])
                lo = highest_zero_loss(mine)
                hi = next((r["rate"] for r in mine if r["lost"] and (lo is None or r["rate"] > lo)), None)
                if lo is None or hi is None or hi - lo <= 200:
                    break
                mid = int(round((lo + hi) / 2, -2))
                try:
                    r = trial(kind, mid, args, log_dir, bag_root)
                except RuntimeError as err:
                    print(f"  {kind} at {mid} msgs/s failed: {err}", flush=True)
                    failed = True
                    break
                r["refine"] = True
                rates.append(r)
                print(f"  {kind:>8} {mid:>6} msgs/s (refine): published {r['published']}, received {r['received']}, "
                      f"lost {r['lost']}", flush=True)
        if not args.skip_cameras:
            print(f"cameras: {args.cameras} x 84x84 rgb8 at {args.camera_rate:g} Hz for {args.camera_duration:g} s",
                  flush=True)
            try:
                cams = camera_trial(args, log_dir, bag_root)
            except RuntimeError as err:
                print(f"  camera trial failed: {err}", flush=True)
                failed = True
    finally:
        if tmp is not None:
            tmp.cleanup()
    info_end = machine_info()

    # ------------------------------------------------------------------ results
    summary: dict[str, Any] = {}
    if rates:
        print()
        print(f"(a) small messages ({args.msg}), reliable, {args.duration:g} s per rate, executor {args.executor}")
        by = {(r["kind"], r["rate"]): r for r in rates}
        rows = []
        for rate in sorted({r["rate"] for r in rates}):
            row: list[Any] = [rate]
            for kind in ("recorder", "raw"):
                r = by.get((kind, rate))
                if r is None:
                    row += ["-", "-", "-"]
                    continue
                flag = "" if r["publisher_kept_up"] else " (pub slow)"
                row += [r["published"], r["received"], f"{r['lost']}{flag}"]
            rows.append(row)
        print_table(["rate [msgs/s]", "rec published", "rec recorded", "rec lost", "raw published", "raw received",
                     "raw lost"], rows)
        rec_max = highest_zero_loss([r for r in rates if r["kind"] == "recorder"])
        raw_runs = [r for r in rates if r["kind"] == "raw"]
        raw_max = highest_zero_loss(raw_runs)
        top = max(r["rate"] for r in raw_runs) if raw_runs else None
        raw_bound = raw_max is not None and raw_max == top  # raw never lost: its true limit is higher
        rec_bound = rec_max is not None and rec_max == top
        ratio = (rec_max / raw_max) if rec_max and raw_max else (0.0 if raw_max and not rec_max else None)
        if ratio is None:
            verdict, note = "-", ""
        elif rec_bound and raw_bound:  # neither lost anything: equal over the whole tested range
            verdict, note = "yes", " (both lossless at every tested rate)"
        elif raw_bound:  # the raw limit is above the top rate, so the true ratio is at most this
            verdict, note = ("NO" if ratio < TARGET_RATIO else "? (raw limit untested)"), " (upper bound)"
        else:
            verdict, note = ("yes" if ratio >= TARGET_RATIO else "NO"), ""
        key = by.get(("recorder", KEY_RATE))
        key_raw = by.get(("raw", KEY_RATE))
        slow = [f"{r['kind']}@{r['rate']}" for r in rates if not r["publisher_kept_up"]]
        print()
        print_table(["result", "value", "goal", "met"], [
            ["recorder: highest zero-loss rate [msgs/s]", f"{fmt(rec_max)}{' (>=, never lost)' if rec_bound else ''}",
             "", ""],
            ["raw subscriber: highest zero-loss rate [msgs/s]",
             f"{fmt(raw_max)}{' (>=, never lost)' if raw_bound else ''}", "", ""],
            ["ratio recorder / raw", f"{fmt(ratio, 2)}{note}", f">= {TARGET_RATIO}", verdict],
            [f"recorder zero loss at {KEY_RATE:,} msgs/s",
             "not tested" if key is None else f"lost {key['lost']} of {key['published']}", "0 lost",
             "-" if key is None else ("yes" if key["lost"] == 0 else "NO")],
            [f"raw subscriber at {KEY_RATE:,} msgs/s",
             "not tested" if key_raw is None else f"lost {key_raw['lost']} of {key_raw['published']}", "", ""],
        ])
        if slow:
            print(f"publisher below 95 % of the target rate (busy machine?): {', '.join(slow)}")
        summary = {"recorder_zero_loss_rate": rec_max, "raw_zero_loss_rate": raw_max,
                   "raw_zero_loss_rate_is_lower_bound": raw_bound, "ratio": ratio,
                   "recorder_zero_loss_rate_is_lower_bound": rec_bound, "ratio_goal": TARGET_RATIO,
                   "ratio_verdict": verdict + note,
                   "recorder_at_5000": key, "raw_at_5000": key_raw, "publisher_slow": slow}
    if cams is not None:
        print()
        print(f"(b) {args.cameras} cameras, sensor_msgs/Image 84x84 rgb8, {args.camera_rate:g} Hz each, reliable, "
              f"{args.camera_duration:g} s, one recorder")
        print_table(["topic", "published", "recorded", "lost", "achieved [Hz]"],
                    [[c["topic"], c["published"], c["received"], c["lost"], f"{c['achieved_rate']:.1f}"]
                     for c in cams["cameras"]]
                    + [["total", cams["published"], cams["received"], cams["lost"], ""]])
        print(f"camera recording loss: {cams['lost']} ({'zero: met' if cams['lost'] == 0 else 'NOT zero'})")
    print(f"load average: start {info_start['loadavg']}, end {info_end['loadavg']} ({info_start['cpus']} CPUs)")

    result = {"benchmark": "recorder", "executor": args.executor, "msg": args.msg, "duration_s": args.duration,
              "qos_depth": args.qos_depth, "pub_depth": args.pub_depth, "rates": rates, "summary": summary,
              "cameras": cams, "machine": {"start": info_start, "end": info_end}}
    out_json = args.out_dir / "recorder.json"
    save_json(out_json, result)
    print(f"wrote {out_json}")
    if not args.no_plot and (rates or cams):
        out_png = args.out_dir / "recorder.png"
        plot(out_png, rates, cams,
             f"f2c recorder vs bare raw subscriber ({args.executor} executor): zero-loss up to "
             f"{fmt(summary.get('recorder_zero_loss_rate'))} vs {fmt(summary.get('raw_zero_loss_rate'))} msgs/s")
        print(f"wrote {out_png}")
    if args.keep_bags:
        print(f"bags kept under {bag_root}")
    elif bag_root.exists():
        shutil.rmtree(bag_root, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(run_main(main, PROG))

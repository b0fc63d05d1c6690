"""``f2c dashboard`` (``f2c-dashboard``): serve a live web page of a running graph on loopback.

    f2c dashboard                                  # the Bipedal scenario's topics, http://127.0.0.1:8765/
    f2c dashboard --scenario sumo --port 9000      # config/sumo_ros.yaml
    f2c launch --belief-param view_information:=true --mode free --episodes 0 &   # something to show

An rclpy node (:class:`DashboardNode`, in a background thread) subscribes to the scenario's belief, per-view
information, reward and ``/diagnostics`` topics and feeds :class:`f2c_ros.dashboard.feed.DashboardFeed`; the
aiohttp server (:mod:`f2c_ros.dashboard.server`) serves the page and the stream from it in the main thread. The
per-view information panel stays empty unless the belief node publishes it (``-p view_information:=true`` or
``belief.view_information`` in the scenario). ``--host`` other than loopback exposes the page to the network:
the default is 127.0.0.1 on purpose.
"""
from __future__ import annotations

import argparse
import sys
import threading
from collections.abc import Sequence
from typing import Any

from f2c_core.errors import UserError, run_command
from f2c_ros.dashboard.feed import DashboardFeed

__all__ = ["DashboardNode", "main"]


class DashboardNode:
    """Subscriptions feeding ``feed`` from the topics of ``scen`` (built on ``node``, an rclpy Node)."""

    def __init__(self, node: Any, scen: Any, feed: DashboardFeed) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from f2c_ros.wire.contract import BeliefCodec, RewardCodec
        from f2c_ros.wire.message_types import VIEW_STATE, AdapterError
        from f2c_ros.wire.ros_env import get_message_class

        self.node, self.feed = node, feed
        self.errors = 0
        t = scen.topics
        belief_codec, reward_codec = BeliefCodec(), RewardCodec()
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)   # matches reliable publishers too

        def on_belief(msg: Any) -> None:
            try:
                b = belief_codec.decode(msg)[0]
            except AdapterError:
                self.errors += 1
                return
            feed.on_belief(b.stamp_ns, b.episode, b.fused, b.variance)

        def on_info(msg: Any) -> None:
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            feed.on_information(stamp, list(msg.names), list(msg.data))

        def on_reward(msg: Any) -> None:
            try:
                r = reward_codec.decode(msg)[0]
            except AdapterError:
                self.errors += 1
                return
            feed.on_reward(r.stamp_ns, r.episode_return, r.done)

        def on_diag(msg: Any) -> None:
            rows = []
            for st in msg.status:
                view = st.name.rsplit(": ", 1)[-1]
                level = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}.get(int.from_bytes(bytes(st.level), "little")
                                                                        if isinstance(st.level, (bytes, bytearray))
                                                                        else int(st.level), "?")
                rows.append((view, level, {kv.key: kv.value for kv in st.values}))
            feed.on_diagnostics(rows)

        self.subs = [
            node.create_subscription(belief_codec.message_class, t.belief, on_belief, qos),
            node.create_subscription(get_message_class(VIEW_STATE), t.information, on_info, qos),
            node.create_subscription(reward_codec.message_class, t.reward, on_reward, qos),
            node.create_subscription(DiagnosticArray, t.diagnostics, on_diag, 10),
        ]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="f2c dashboard", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", nargs="?", help="scenario YAML (default: config/bipedal_ros.yaml)")
    p.add_argument("--scenario", dest="scenario_name", metavar="NAME",
                   help="the repository's scenario NAME (bipedal, sumo, metaworld) instead of a path")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default: loopback only)")
    p.add_argument("--port", type=int, default=8765, help="TCP port (default 8765; 0 = any free one)")
    p.add_argument("--history", type=int, default=3000, help="ticks a newly opened page gets (default 3000)")
    return p


def main(argv: Sequence[str] | None = None, args: argparse.Namespace | None = None) -> int:
    """Entry point: one stderr line and exit status 2 on bad input."""
    if args is None:
        parser = build_parser()
        return run_command(parser, main, None, parser.parse_args(argv))
    import socket

    from aiohttp import web

    from f2c_ros.dashboard.server import make_app
    from f2c_ros.launch.plan import scenario_file
    from f2c_ros.scenario import load_scenario

    scen = load_scenario(scenario_file(args.scenario, args.scenario_name))
    if not 0 <= args.port < 65536:
        raise UserError(f"--port {args.port}: not a TCP port")
    feed = DashboardFeed(scen.view_names, args.history)

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from f2c_ros.wire.ros_env import ensure_ros_env

    ensure_ros_env()
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("f2c_dashboard", context=context)
    DashboardNode(node, scen, feed)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set() and context.ok():
            executor.spin_once(timeout_sec=0.1)

    thread = threading.Thread(target=spin, name="rclpy", daemon=True)
    thread.start()
    sock = socket.socket(socket.AF_INET6 if ":" in args.host else socket.AF_INET)
    try:
        sock.bind((args.host, args.port))
    except OSError as err:
        raise UserError(f"cannot serve on {args.host}:{args.port}: {err.strerror}") from None
    host, port = sock.getsockname()[:2]
    print(f"f2c dashboard: http://{host}:{port}/ ({scen.path.name}: {', '.join(scen.view_names)})", flush=True)
    try:
        web.run_app(make_app(feed, scen.name), sock=sock, print=None, handle_signals=True)
    finally:
        stop.set()
        thread.join(timeout=2)
        node.destroy_node()
        rclpy.shutdown(context=context)
        print(f"f2c dashboard: {feed.counts['beliefs']} beliefs, {feed.counts['information']} information, "
              f"{feed.counts['rewards']} rewards, {feed.counts['diagnostics']} diagnostics received", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``f2c foxglove`` (``f2c-foxglove``): serve the running graph's topics live to Foxglove, from Python.

    f2c foxglove                                   # every topic, ws://127.0.0.1:8765 (Foxglove: "Open connection")
    f2c foxglove --port 8766 --exclude '/f2c/camera/*'
    f2c foxglove --topics /f2c/belief /f2c/sensors/lidar /diagnostics

The foxglove-sdk package's WebSocket server (its Rust core, in-process: no C++ ROS bridge and no other process)
with one channel per ROS topic: message encoding ``cdr`` and the topic's ``ros2msg`` schema, the same definition
text a rosbag2 MCAP bag holds (:func:`f2c_ros.bags.bag_writer.message_definition`, ``f2c_msgs`` types included).
The topics are found and subscribed exactly as the recorder does (:class:`f2c_ros.bags.recorder.Recorder`: the same
discovery, topic selection and QoS choice, raw subscriptions), and each message's CDR bytes go to Foxglove
untouched, stamped with their receive time: what Foxglove shows is what a bag of the same run would hold, so the
layout ``config/foxglove/<scenario>.json`` (:mod:`f2c_ros.launch.foxglove_layout`) works live as it does on a bag.

The server binds 127.0.0.1 unless ``--host`` says otherwise (another address exposes the graph's data to the
network). Stop with Ctrl-C: per-topic counts are printed.
"""
from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import Any

from f2c_core.errors import exit_with_error
from f2c_ros.bags.bag_writer import message_definition
from f2c_ros.bags.recorder import DEFAULT_QOS_DEPTH, Recorder, RecorderCore, TopicSelection, spin_until
from f2c_ros.runtime import RosSession
from f2c_ros.wire.ros_env import ensure_ros_env

__all__ = ["DEFAULT_PORT", "FoxgloveSink", "build_parser", "main"]

DEFAULT_PORT = 8765
"""Foxglove's own default WebSocket port."""


class FoxgloveSink:
    """Where :class:`~f2c_ros.bags.recorder.RecorderCore` puts what it receives, instead of a bag: one foxglove-sdk
    channel per topic, on the server of ``context``. Has the two calls the core makes of a bag writer
    (:meth:`add_topic`, :meth:`write`) and ``counts``.

    Args:
        context: The ``foxglove.Context`` the server was started with (channels log to its sinks only).
        typestore: Message definitions (the ROS 2 Jazzy store by default, ``f2c_msgs`` loaded on demand).
    """

    def __init__(self, context: Any, typestore: Any = None) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.context = context
        self.typestore = typestore if typestore is not None else get_typestore(Stores.ROS2_JAZZY)
        self.channels: dict[str, Any] = {}
        self.counts: dict[str, int] = {}

    def add_topic(self, name: str, msgtype: str, offered_qos_profiles: Any = "", type_hash: str | None = None
                  ) -> str:
        """Open the channel of topic ``name`` (schema: ``msgtype``'s full definition); returns its handle.

        Raises:
            UnknownMessageTypeError: No definition of ``msgtype`` (the core then skips the topic and says why).
        """
        import foxglove

        encoding, msgdef = message_definition(self.typestore, msgtype, f" (topic {name})")
        schema = foxglove.Schema(name=msgtype, encoding=encoding, data=msgdef.encode("utf8"))
        self.channels[name] = foxglove.Channel(name, schema=schema, message_encoding="cdr", context=self.context,
                                               metadata={"type_hash": type_hash or ""})
        self.counts[name] = 0
        return name

    def write(self, handle: str, log_time_ns: int, data: bytes) -> None:
        """Send one message's CDR bytes to the clients subscribed to its channel."""
        self.channels[handle].log(bytes(data), log_time=log_time_ns)
        self.counts[handle] += 1

    def maybe_flush(self) -> None:
        """Nothing to checkpoint (the recorder's node calls this between spins)."""

    def close(self) -> None:
        for channel in self.channels.values():
            channel.close()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="f2c-foxglove",
        description=__doc__.split("\n\n", 2)[2].split("\n\nThe server binds")[0].strip(),
        epilog="examples:\n  f2c foxglove\n  f2c foxglove --port 8766 --exclude '/f2c/camera/*'\n"
               "  f2c foxglove --topics /f2c/belief /f2c/sensors/lidar /diagnostics\n\n"
               "Foxglove: Open connection -> Foxglove WebSocket -> ws://127.0.0.1:8765",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to bind (default 127.0.0.1, loopback: another address exposes the graph)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"TCP port (default {DEFAULT_PORT}; 0 = any "
                                                                       "free port, printed)")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="serve exactly these topics (default: every "
                                                                      "topic, found while running)")
    parser.add_argument("--exclude", nargs="+", default=[], metavar="TOPIC",
                        help="topics (or fnmatch patterns such as '/f2c/camera/*') never served")
    parser.add_argument("--discovery-period", type=float, default=0.5, metavar="S",
                        help="how often to look for new topics (default 0.5 s)")
    parser.add_argument("--qos-depth", type=int, default=DEFAULT_QOS_DEPTH, metavar="N",
                        help=f"keep-last depth of the subscriptions (default {DEFAULT_QOS_DEPTH})")
    parser.add_argument("--duration", type=float, default=None, metavar="S", help="stop by itself after S seconds")
    parser.add_argument("--executor", choices=["events", "single"], default="events", help="rclpy executor")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not 0 <= args.port <= 65535:
        exit_with_error(parser, f"--port {args.port}: not a TCP port")
    if args.qos_depth < 1 or args.discovery_period <= 0:
        exit_with_error(parser, "--qos-depth must be >= 1 and --discovery-period positive")
    ensure_ros_env()
    import foxglove

    context = foxglove.Context()
    try:
        server = foxglove.start_server(name="f2c", host=args.host, port=args.port, context=context,
                                       supported_encodings=["cdr"])
    except Exception as err:  # the SDK raises its own error type for a port in use or a bad address
        print(f"f2c-foxglove: error: cannot serve on {args.host}:{args.port}: {err}", file=sys.stderr)
        return 2
    sink = FoxgloveSink(context)
    core = RecorderCore(sink, TopicSelection(topics=args.topics, exclude=args.exclude), qos_depth=args.qos_depth)
    print(f"f2c-foxglove: serving on ws://{args.host}:{server.port} (Foxglove: Open connection -> Foxglove "
          "WebSocket)", flush=True)
    node = None
    try:
        with RosSession() as ros:
            try:
                node = Recorder(core, discovery_period_s=args.discovery_period, node_name="f2c_foxglove",
                                verb="serving")
                executor = ros.executor(args.executor, node)
                deadline = None if args.duration is None else time.monotonic() + args.duration
                spin_until(executor, lambda: not ros.ok or (deadline is not None and time.monotonic() >= deadline),
                           tick=node.tick)
            finally:
                ros.close_executor()
                if node is not None:
                    node.destroy_node()
    finally:
        sink.close()
        server.stop()
    print(f"f2c-foxglove: served {sum(sink.counts.values())} messages on {len(sink.counts)} topics", flush=True)
    for name, n in sorted(sink.counts.items()):
        print(f"  {name}: {n}")
    for name, why in sorted(core.skipped.items()):
        print(f"  not served: {name}: {why}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``f2c-record``: record ROS 2 topics into a rosbag2 (MCAP) bag, raw CDR, crash tolerant.

The logic (which topics to record, with which QoS, and what to do with a message) lives in
:class:`TopicSelection`, :func:`choose_subscription_qos` and :class:`RecorderCore`, which need no ROS
graph. :class:`Recorder` is the thin rclpy ``Node`` that wires graph discovery, raw subscriptions and
periodic work to them; :func:`main` is the command line.

Behaviour worth knowing:

* Subscriptions are ``raw=True``: the CDR bytes go to the bag untouched (no deserialisation).
* QoS: reliable, keep-last ``--qos-depth`` (1000 by default; keep-last 10 loses messages during
  30-100 ms stalls at ~1k msgs/s). If any publisher of a topic is best effort the recorder
  subscribes best effort (a reliable subscription would receive nothing from it); it subscribes
  transient-local when every publisher is transient-local (to get latched messages).
* ``log_time`` is the system time at which the callback runs (ns), like rosbag2.
* The bag is checkpointed every ``--flush-interval`` seconds or ``--chunk-size`` bytes
  (see :mod:`f2c_ros.bags.bag_writer`): after SIGKILL it is still a readable bag holding everything up
  to the last checkpoint. SIGINT/SIGTERM finish cleanly: the queues are drained, the bag closed,
  and per-topic counts printed.
"""

from __future__ import annotations

import argparse
import fnmatch
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from f2c_core.errors import exit_with_error
from f2c_ros.bags.bag_writer import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_FLUSH_INTERVAL_S,
    BagExistsError,
    BagWriter,
    UnknownMessageTypeError,
    recover_bag,
)
from f2c_ros.runtime import RosSession
from f2c_ros.wire.ros_env import ensure_ros_env, get_message_class

__all__ = [
    "DEFAULT_QOS_DEPTH",
    "RecorderCore",
    "SubscriptionPlan",
    "TopicSelection",
    "choose_subscription_qos",
    "main",
    "qos_from_rclpy",
]

DEFAULT_QOS_DEPTH = 1000
"""Keep-last depth of the recorder's subscriptions (keep-last 10 is not lossless: a 30-100 ms stall drops messages
from ~1k msgs/s; keep-last 100 held 7k msgs/s with no loss on the 2-core development machine)."""


# --------------------------------------------------------------------------------------------
# Plain logic (no rclpy)
# --------------------------------------------------------------------------------------------
@dataclass
class TopicSelection:
    """Which topics to record.

    Attributes:
        topics: Exact topic names to record; ``None`` records every topic discovered.
        exclude: Topic names or ``fnmatch`` patterns (``/camera/*``) never recorded.
        include_hidden: Also record hidden topics (a name component starting with ``_``) with ``--all``.
    """

    topics: list[str] | None = None
    exclude: list[str] = field(default_factory=list)
    include_hidden: bool = False

    def wants(self, name: str) -> bool:
        """True when topic ``name`` should be recorded."""
        if any(name == pat or fnmatch.fnmatchcase(name, pat) for pat in self.exclude):
            return False
        if self.topics is not None:
            return name in self.topics
        hidden = any(part.startswith("_") for part in name.split("/") if part)
        return self.include_hidden or not hidden


def qos_from_rclpy(profile: Any) -> Qos:
    """Convert an ``rclpy.qos.QoSProfile`` into the ``rosbags`` QoS tuple stored in the bag.

    The rmw enum values are the ones rosbag2 uses, so the integers carry over unchanged.
    Durations are split into (sec, nsec); "infinite" stays rmw's INT64_MAX nanoseconds.
    """

    def duration(value: Any) -> QosTime:
        ns = int(getattr(value, "nanoseconds", value))
        sec, nsec = divmod(ns, 1_000_000_000)
        return QosTime(sec, nsec)

    def enum(kind: Any, value: Any, unknown: Any) -> Any:
        try:
            return kind(int(value))
        except ValueError:
            return unknown

    return Qos(
        enum(QosHistory, profile.history, QosHistory.UNKNOWN),
        int(profile.depth),
        enum(QosReliability, profile.reliability, QosReliability.UNKNOWN),
        enum(QosDurability, profile.durability, QosDurability.UNKNOWN),
        duration(profile.deadline),
        duration(profile.lifespan),
        enum(QosLiveliness, profile.liveliness, QosLiveliness.UNKNOWN),
        duration(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )


@dataclass(frozen=True)
class SubscriptionQos:
    """The recorder's QoS for one topic (history is always keep-last ``depth``)."""

    reliable: bool
    transient_local: bool
    depth: int


def choose_subscription_qos(offered: Sequence[Qos], depth: int = DEFAULT_QOS_DEPTH) -> SubscriptionQos:
    """Pick the recorder's QoS for a topic from its publishers' offered QoS.

    Reliable unless some publisher is best effort (a reliable reader does not match a best-effort
    writer, so it would record nothing); transient-local only when every publisher is.

    Raises:
        ValueError: ``depth`` < 1.
    """
    if depth < 1:
        raise ValueError(f"QoS depth must be >= 1, got {depth}")
    best_effort = any(q.reliability == QosReliability.BEST_EFFORT for q in offered)
    transient = bool(offered) and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    return SubscriptionQos(reliable=not best_effort, transient_local=transient, depth=depth)


@dataclass(frozen=True)
class SubscriptionPlan:
    """A topic the recorder decided to subscribe to."""

    topic: str
    msgtype: str
    qos: SubscriptionQos
    offered: tuple[Qos, ...]
    type_hash: str | None


@dataclass(frozen=True)
class PublisherInfo:
    """What the graph says about one publisher (decoupled from rclpy's TopicEndpointInfo)."""

    msgtype: str
    qos: Qos
    type_hash: str | None = None


class RecorderCore:
    """Decides what to subscribe to and writes what arrives; knows nothing about rclpy.

    Args:
        bag: An open :class:`~f2c_ros.bags.bag_writer.BagWriter`.
        selection: Which topics to record.
        qos_depth: Keep-last depth of the subscriptions.
        now_ns: Clock for log_time (receive time), ``time.time_ns`` by default.
    """

    def __init__(
        self,
        bag: BagWriter,
        selection: TopicSelection,
        qos_depth: int = DEFAULT_QOS_DEPTH,
        now_ns: Callable[[], int] = time.time_ns,
    ) -> None:
        self.bag = bag
        self.selection = selection
        self.qos_depth = qos_depth
        self.now_ns = now_ns
        self.subscribed: dict[str, SubscriptionPlan] = {}
        self.skipped: dict[str, str] = {}
        self.handles: dict[str, Any] = {}

    def plan(
        self,
        names_and_types: Iterable[tuple[str, Sequence[str]]],
        publishers: Callable[[str], Sequence[PublisherInfo]],
    ) -> list[SubscriptionPlan]:
        """Return the newly discovered topics to subscribe to, and register them in the bag.

        Args:
            names_and_types: ``Node.get_topic_names_and_types()`` output.
            publishers: Publisher info for a topic name (``get_publishers_info_by_topic``).
        """
        plans: list[SubscriptionPlan] = []
        for name, types in names_and_types:
            if name in self.subscribed or name in self.skipped or not self.selection.wants(name):
                continue
            if not types:
                continue
            pubs = [p for p in publishers(name) if p.msgtype == types[0]]
            if not pubs:
                continue  # only subscribers so far: wait for a publisher to learn its QoS
            msgtype = types[0]
            if len(types) > 1:
                self.skipped_note(name, f"several types {list(types)}; recording {msgtype} only")
            offered = tuple(p.qos for p in pubs)
            type_hash = next((p.type_hash for p in pubs if p.type_hash), None)
            try:
                handle = self.bag.add_topic(name, msgtype, offered, type_hash=type_hash)
            except UnknownMessageTypeError as err:
                self.skipped[name] = str(err)
                continue
            plan = SubscriptionPlan(
                name, msgtype, choose_subscription_qos(offered, self.qos_depth), offered, type_hash
            )
            self.subscribed[name] = plan
            self.handles[name] = handle
            plans.append(plan)
        return plans

    def skipped_note(self, name: str, note: str) -> None:
        """Remember a remark about a topic (printed in the summary)."""
        self.skipped.setdefault(f"{name} (note)", note)

    def missing_topics(self) -> list[str]:
        """Requested topics (``--topics``) that have not been subscribed yet."""
        if self.selection.topics is None:
            return []
        return [t for t in self.selection.topics if t not in self.subscribed and self.selection.wants(t)]

    def on_message(self, topic: str, data: bytes, log_time_ns: int | None = None) -> None:
        """Write one raw message; ``log_time_ns`` defaults to now (receive time)."""
        self.bag.write(self.handles[topic], self.now_ns() if log_time_ns is None else log_time_ns, data)

    def total(self) -> int:
        """Messages recorded so far."""
        return sum(self.bag.counts.values())

    def summary(self) -> str:
        """Human-readable per-topic counts."""
        counts = self.bag.counts
        lines = [f"recorded {sum(counts.values())} messages on {len(counts)} topics into {self.bag.path} "
                 f"({self.bag.checkpoints} checkpoints, longest {self.bag.checkpoint_max_s * 1e3:.1f} ms)"]
        lines += [f"  {name}: {n}" for name, n in sorted(counts.items())]
        lines += [f"  not recorded {name}: {why}" for name, why in sorted(self.skipped.items())]
        lines += [f"  never seen: {t}" for t in self.missing_topics()]
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# rclpy wiring
# --------------------------------------------------------------------------------------------
class Recorder(Node):
    """rclpy node around :class:`RecorderCore`: graph discovery, raw subscriptions, checkpoints.

    Periodic work (discovery, bag checkpoints) runs from :meth:`tick`, which the spin loop calls
    between ``spin_once`` calls, not from executor timers, so it does not depend on how an
    executor schedules timers (``EventsExecutor.spin()`` with only a timer was seen here to burn
    100% CPU without ever firing it).

    Note: a publisher process started within about a second of the recorder was seen to take up
    to ~2.5 s to appear in the recorder's graph (Fast DDS participant discovery), so the first
    messages of a publisher that does not wait for subscribers can be missed, as with rosbag2.

    Args:
        core: The recording logic (owns the open bag).
        discovery_period_s: How often the graph is searched for new topics.
        node_name: ROS node name.
        context: rclpy context (the default one when ``None``).
        verb: How the log line of a new topic begins ("recording /topic [type] ...").
    """

    def __init__(
        self,
        core: RecorderCore,
        *,
        discovery_period_s: float = 0.5,
        node_name: str = "f2c_recorder",
        context: Any = None,
        verb: str = "recording",
    ) -> None:
        super().__init__(node_name, context=context, start_parameter_services=False)
        self.core = core
        self.verb = verb
        self.recording: dict[str, Any] = {}
        self.discovery_period_s = discovery_period_s
        self._next_discovery = 0.0
        self.tick()

    def tick(self, now: float | None = None) -> None:
        """Discover new topics when the period is up, and let the bag checkpoint if due."""
        now = time.monotonic() if now is None else now
        if now >= self._next_discovery:
            self._next_discovery = now + self.discovery_period_s
            self.discover()
        self.core.bag.maybe_flush()

    def _publisher_info(self, topic: str) -> list[PublisherInfo]:
        infos = []
        for info in self.get_publishers_info_by_topic(topic):
            type_hash = str(info.topic_type_hash)
            infos.append(PublisherInfo(info.topic_type, qos_from_rclpy(info.qos_profile),
                                       None if type_hash == "INVALID" else type_hash))
        return infos

    def discover(self) -> None:
        """Look at the graph and subscribe to newly seen topics that the selection wants."""
        for plan in self.core.plan(self.get_topic_names_and_types(), self._publisher_info):
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=plan.qos.depth,
                reliability=ReliabilityPolicy.RELIABLE if plan.qos.reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=(DurabilityPolicy.TRANSIENT_LOCAL if plan.qos.transient_local
                            else DurabilityPolicy.VOLATILE),
            )
            self.recording[plan.topic] = self.create_subscription(
                get_message_class(plan.msgtype), plan.topic,
                _raw_writer(self.core.bag, self.core.handles[plan.topic], self.core.now_ns), qos, raw=True
            )
            self.get_logger().info(
                f"{self.verb} {plan.topic} [{plan.msgtype}] "
                f"{'reliable' if plan.qos.reliable else 'best_effort'}"
                f"{', transient_local' if plan.qos.transient_local else ''}, keep_last {plan.qos.depth}"
            )


def _raw_writer(bag: BagWriter, handle: Any, now_ns: Callable[[], int]) -> Callable[[bytes], None]:
    """Subscription callback: write the raw bytes with the receive time (kept minimal: hot path)."""
    write = bag.write

    def callback(data: bytes) -> None:
        write(handle, now_ns(), data)

    return callback


def spin_until(executor: Any, stop: Callable[[], bool], period_s: float = 0.05,
               tick: Callable[[], None] | None = None, check_every_s: float = 0.01) -> None:
    """Spin ``executor`` until ``stop()`` is true; ``stop()`` and ``tick()`` run between spins, at most every
    ``check_every_s`` (each ``spin_once`` handles one message: checking after every one cost the recorder
    ~0.8 us per message, bench/README.md) and at least every ``period_s``.

    ``spin_once`` in a loop, not ``spin()``: the EventsExecutor of the rclpy 7.1.6 wheels has no
    timeout on ``spin()``, and a plain ``spin()`` was seen here to busy-loop and starve timers.
    Measured here (Fast DDS, loopback): EventsExecutor + this loop recorded 30,000 of 30,000
    messages published at ~15k msgs/s; SingleThreadedExecutor 16,579 of 30,000.
    """
    monotonic = time.monotonic
    next_check = 0.0
    while True:
        now = monotonic()
        if now >= next_check:
            if stop():
                return
            if tick is not None:
                tick()
            next_check = now + check_every_s
        executor.spin_once(timeout_sec=period_s)


def drain(executor: Any, counter: Callable[[], int], quiet_s: float = 0.2, limit_s: float = 2.0) -> None:
    """Keep spinning until ``counter()`` has not changed for ``quiet_s`` (at most ``limit_s``)."""
    deadline = time.monotonic() + limit_s
    last, last_change = counter(), time.monotonic()
    while time.monotonic() < deadline and time.monotonic() - last_change < quiet_s:
        executor.spin_once(timeout_sec=0.02)
        if (now_count := counter()) != last:
            last, last_change = now_count, time.monotonic()


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The ``f2c-record`` argument parser."""
    parser = argparse.ArgumentParser(
        prog="f2c-record",
        description=(
            "Record ROS 2 topics into a rosbag2 directory (metadata.yaml + MCAP, raw CDR). "
            "Stop with Ctrl-C (SIGINT) or SIGTERM: the bag is closed and counts are printed. "
            "A recorder killed with SIGKILL still leaves a readable bag holding everything up to "
            "its last checkpoint (at most --flush-interval seconds are lost)."
        ),
        epilog=(
            "examples:\n"
            "  f2c-record -o bags/run1 --topics /joint_states /lidar\n"
            "  f2c-record -o bags/run2 --all --exclude '/camera/*'\n"
            "  f2c-record --recover bags/broken -o bags/fixed"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("-o", "--output", required=True, type=Path,
                        help="bag directory to create (must not exist)")
    what = parser.add_mutually_exclusive_group()
    what.add_argument("--topics", nargs="+", metavar="TOPIC",
                      help="record exactly these topics (subscribed as soon as a publisher appears)")
    what.add_argument("-a", "--all", action="store_true",
                      help="record every topic, discovering new ones while running")
    what.add_argument("--recover", type=Path, metavar="BAG",
                      help="no recording: copy the intact messages of a damaged bag into --output")
    parser.add_argument("--exclude", nargs="+", default=[], metavar="TOPIC",
                        help="topics (or fnmatch patterns such as '/camera/*') never to record")
    parser.add_argument("--include-hidden", action="store_true",
                        help="with --all, also record hidden topics (a name part starting with '_')")
    parser.add_argument("--qos-depth", type=int, default=DEFAULT_QOS_DEPTH, metavar="N",
                        help=f"keep-last depth of the subscriptions (default {DEFAULT_QOS_DEPTH}; "
                             "10 loses messages during short stalls)")
    parser.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, metavar="BYTES",
                        help=f"checkpoint when a chunk holds this many bytes (default {DEFAULT_CHUNK_SIZE})")
    parser.add_argument("--flush-interval", type=float, default=DEFAULT_FLUSH_INTERVAL_S, metavar="S",
                        help="checkpoint at least this often while messages arrive: the most a SIGKILL "
                             f"can lose (default {DEFAULT_FLUSH_INTERVAL_S} s)")
    parser.add_argument("--fsync", action="store_true",
                        help="fsync at every checkpoint (survive power loss too; slower)")
    parser.add_argument("--discovery-period", type=float, default=0.5, metavar="S",
                        help="how often to look for new topics (default 0.5 s)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop by itself after S seconds")
    parser.add_argument("--executor", choices=["events", "single"], default="events",
                        help="rclpy executor: EventsExecutor (default, much higher capacity) or "
                             "SingleThreadedExecutor")
    return parser


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Parse and check ``f2c-record`` arguments."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.recover is None and not args.topics and not args.all:
        parser.error("choose what to record: --topics TOPIC [TOPIC ...] or --all")
    if args.qos_depth < 1:
        parser.error("--qos-depth must be >= 1")
    if args.chunk_size < 1 or args.flush_interval < 0 or args.discovery_period <= 0:
        parser.error("--chunk-size and --discovery-period must be positive, --flush-interval >= 0")
    if args.output.exists():
        exit_with_error(parser, f"output bag {str(args.output)!r} exists already; choose another -o or remove it")
    if args.recover is not None and not args.recover.exists():
        exit_with_error(parser, f"--recover {args.recover}: no such file or directory")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``f2c-record``; returns the exit status."""
    args = parse_args(argv)
    if args.recover is not None:
        try:
            counts = recover_bag(args.recover, args.output)
        except (BagExistsError, FileNotFoundError) as err:
            print(f"f2c-record: error: {err}", file=sys.stderr)
            return 2
        print(f"recovered {sum(counts.values())} messages into {args.output}: {counts}", flush=True)
        return 0

    ensure_ros_env()
    import rclpy

    selection = TopicSelection(topics=args.topics, exclude=args.exclude, include_hidden=args.include_hidden)
    try:
        bag = BagWriter(args.output, chunk_size=args.chunk_size, flush_interval_s=args.flush_interval,
                        fsync=args.fsync).open()
    except (BagExistsError, FileNotFoundError) as err:
        print(f"f2c-record: error: {err}", file=sys.stderr)
        return 2
    core = RecorderCore(bag, selection, qos_depth=args.qos_depth)
    node = None
    try:
        with RosSession() as ros:
            try:
                node = Recorder(core, discovery_period_s=args.discovery_period)
                executor = ros.executor(args.executor, node)
                print(f"f2c-record: recording into {args.output} with {type(executor).__name__}", flush=True)
                deadline = None if args.duration is None else time.monotonic() + args.duration
                spin_until(executor, lambda: not ros.ok or (deadline is not None and time.monotonic() >= deadline),
                           tick=node.tick)
                if rclpy.ok():
                    drain(executor, core.total)
            finally:
                ros.close_executor()
                if node is not None:
                    node.destroy_node()
    finally:
        bag.close()
    print(core.summary(), flush=True)
    for warning in bag.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

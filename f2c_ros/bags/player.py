"""``f2c-play``: replay a rosbag2 bag with its original timing (raw CDR, no deserialisation).

:class:`PlaybackSchedule` is the plain logic: which message (or ``/clock`` tick) is due at which
wall-clock offset, given ``--rate``, ``--start-offset``, ``--exclude`` and ``--loop``. It needs no
rclpy and is what the tests drive. :class:`Player` is the rclpy node: it reads the bag with
``rosbags``' ``AnyReader``, creates one publisher per topic for its recorded message type and
publishes the recorded bytes as they are (rclpy's ``Publisher.publish`` accepts ``bytes`` and sends
them as an already serialised message).

Timing follows log_time (receive time at recording), like ``ros2 bag play``: a message recorded
``dt`` after the playback start time is published ``dt / rate`` after playback began. With
``--loop`` pass ``k`` is shifted by ``k`` bag durations. ``--clock HZ`` publishes
``rosgraph_msgs/Clock`` with the bag time that corresponds to the wall clock, at ``HZ`` ticks per
wall second, so nodes started with ``use_sim_time`` follow the bag.

Replaying through the fusion (``--sensors-only``): a bag of a scenario run also holds what the graph's
nodes computed (``/f2c/belief``, ``/diagnostics``, the simulator's ground truth). To feed a FRESH belief
node, replay only its inputs from the recorded world: the scenario's sensor topics, the sensors' skip
announcements, the episode events, the recorded actions (a_{t-1} of the belief: the commands the run
applied) and ONE clock, the recorded simulator ``/clock`` (sim time, the time base of every stamp in the
bag). ``--exclude VIEW`` (a view name or its topic) then plays the run with that sensor dead: its messages
and its skip announcements are left out. Two clocks on ``/clock`` are refused (:class:`PlayError`):
``--clock`` with a bag whose ``/clock`` is replayed, and ``--clock`` instead of a recorded sim ``/clock``
(the log times are wall time, the stamps sim time: every view would be late). The summary says what was
left out, and which replayed topics were recorded in another message type than the scenario's nodes take
(:func:`type_mismatches`: a bag recorded before the ``f2c_msgs`` types holds the episode events as
``std_msgs/Header`` and the contacts as ``std_msgs/Float32MultiArray``; a fresh node does not receive those).
"""

from __future__ import annotations

import argparse
import sys
import textwrap
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError

from f2c_core.errors import UserError, exit_with_error, one_line, run_command
from f2c_ros.runtime import RosSession
from f2c_ros.wire.message_types import BELIEF, EPISODE_EVENT, JOINT_STATE
from f2c_ros.wire.ros_env import ensure_ros_env, get_message_class

__all__ = ["BagMessage", "PlayError", "PlaybackEvent", "PlaybackSchedule", "Player", "ReplayPlan", "main",
           "plan_replay", "type_mismatches"]

DEFAULT_CLOCK_HZ = 40.0
"""``--clock`` without a value: ticks per wall second (rosbag2's default)."""

CLOCK_TOPIC = "/clock"


class PlayError(UserError, ValueError):
    """A replay that cannot do what was asked (two clocks, no recorded clock for --sensors-only, ...)."""


# --------------------------------------------------------------------------------------------
# Plain logic (no rclpy)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BagMessage:
    """One recorded message."""

    topic: str
    log_time_ns: int
    data: bytes


@dataclass(frozen=True)
class PlaybackEvent:
    """Something to do at ``wall_offset_ns`` after playback started.

    Attributes:
        wall_offset_ns: When, in wall-clock ns since playback start.
        bag_time_ns: The bag time it stands for (the message's log_time, or the clock value).
        topic: Topic to publish on; ``None`` for a ``/clock`` tick.
        data: Raw CDR bytes; ``None`` for a clock tick.
        loop_index: Pass over the bag (0 unless looping).
    """

    wall_offset_ns: int
    bag_time_ns: int
    topic: str | None
    data: bytes | None
    loop_index: int = 0

    @property
    def is_clock(self) -> bool:
        """True for a ``/clock`` tick."""
        return self.topic is None


class PlaybackSchedule:
    """Map bag time to wall time and produce the ordered playback events.

    Args:
        start_ns: First log_time in the bag.
        end_ns: Last log_time in the bag (inclusive).
        rate: Playback speed factor (2.0 = twice as fast).
        start_offset_ns: Skip this much bag time from the start.
        exclude: Topics never published.
        loop: Start over after the last message (forever, or ``max_loops`` passes).
        clock_hz: ``/clock`` ticks per wall second; 0 disables them.
        max_loops: With ``loop``, stop after this many passes (``None`` = forever).

    Raises:
        ValueError: Non-positive rate, negative offset or clock rate, or an offset past the end.
    """

    def __init__(
        self,
        start_ns: int,
        end_ns: int,
        *,
        rate: float = 1.0,
        start_offset_ns: int = 0,
        exclude: Iterable[str] = (),
        loop: bool = False,
        clock_hz: float = 0.0,
        max_loops: int | None = None,
    ) -> None:
        if not rate > 0:
            raise ValueError(f"rate must be > 0, got {rate}")
        if start_offset_ns < 0:
            raise ValueError(f"start offset must be >= 0, got {start_offset_ns} ns")
        if clock_hz < 0:
            raise ValueError(f"clock rate must be >= 0, got {clock_hz}")
        if end_ns < start_ns:
            raise ValueError(f"bag end {end_ns} is before its start {start_ns}")
        self.start_ns = start_ns
        self.end_ns = end_ns
        self.rate = float(rate)
        self.play_start_ns = start_ns + start_offset_ns
        if self.play_start_ns > end_ns:
            raise ValueError(
                f"start offset {start_offset_ns / 1e9:.3f} s is past the end of the bag "
                f"(duration {(end_ns - start_ns) / 1e9:.3f} s)"
            )
        self.exclude = frozenset(exclude)
        self.loop = loop
        self.clock_hz = float(clock_hz)
        self.max_loops = max_loops
        # One pass lasts from the play start to one nanosecond past the last message, so the
        # first message of pass k+1 comes right after the last one of pass k, never together.
        self.pass_ns = self.end_ns - self.play_start_ns + 1

    def wall_offset_ns(self, bag_time_ns: int, loop_index: int = 0) -> int:
        """Wall-clock offset (ns since playback start) at which ``bag_time_ns`` of pass ``loop_index`` is due."""
        return round((bag_time_ns - self.play_start_ns + loop_index * self.pass_ns) / self.rate)

    def bag_time_at(self, wall_offset_ns: int) -> int:
        """Bag time that corresponds to ``wall_offset_ns`` after playback start (for /clock)."""
        elapsed = round(wall_offset_ns * self.rate)
        if self.loop:
            return self.play_start_ns + elapsed % self.pass_ns
        return min(self.play_start_ns + elapsed, self.end_ns)

    def messages(self, read: Callable[[], Iterable[BagMessage]]) -> Iterator[PlaybackEvent]:
        """Message events only, in due order (``read()`` is called once per pass)."""
        loop_index = 0
        while True:
            published = 0
            for msg in read():
                if msg.topic in self.exclude or msg.log_time_ns < self.play_start_ns:
                    continue
                published += 1
                yield PlaybackEvent(
                    self.wall_offset_ns(msg.log_time_ns, loop_index), msg.log_time_ns, msg.topic, msg.data,
                    loop_index,
                )
            loop_index += 1
            if not self.loop or published == 0:
                return
            if self.max_loops is not None and loop_index >= self.max_loops:
                return

    def events(self, read: Callable[[], Iterable[BagMessage]]) -> Iterator[PlaybackEvent]:
        """Messages and ``/clock`` ticks merged in due order (a tick due with a message comes first).

        Without ``loop``, clock ticks stop with the last message.
        """
        if self.clock_hz <= 0:
            yield from self.messages(read)
            return
        tick_ns = 1e9 / self.clock_hz
        tick = 0
        for event in self.messages(read):
            while round(tick * tick_ns) <= event.wall_offset_ns:
                wall = round(tick * tick_ns)
                yield PlaybackEvent(wall, self.bag_time_at(wall), None, None,
                                    int(wall * self.rate // self.pass_ns) if self.loop else 0)
                tick += 1
            yield event


@dataclass
class ReplayPlan:
    """What a replay publishes: see :func:`plan_replay`.

    Attributes:
        exclude: Every topic not replayed.
        left_out: Topic -> why (``--sensors-only`` / ``--exclude``), for the summary.
        excluded_views: Views whose sensor topic is excluded (their skip announcements are dropped too).
        skipped_topic: The topic of the skip announcements (std_msgs/Header, frame_id = the view).
        clock: ``recorded`` (the bag's /clock is replayed), ``generated`` (``--clock``) or ``none``.
    """

    exclude: set[str]
    left_out: dict[str, str]
    excluded_views: set[str]
    skipped_topic: str | None
    clock: str

    def drops(self, msg: BagMessage) -> bool:
        """True for a message of a replayed topic that is still not published: a skip announcement of an
        excluded view (a dead sensor announces nothing)."""
        return (bool(self.excluded_views) and msg.topic == self.skipped_topic
                and header_frame_id(msg.data) in self.excluded_views)


def plan_replay(topic_counts: dict[str, int], *, exclude: Iterable[str] = (), sensors_only: bool = False,
                clock_hz: float = 0.0, scenario: Any = None) -> ReplayPlan:
    """Decide which topics of a bag (``topic_counts``: topic -> recorded messages) are replayed.

    ``exclude`` holds topics or view names of ``scenario`` (a :class:`f2c_ros.scenario.Scenario`; needed for
    ``sensors_only`` and view names). With ``sensors_only`` only the belief node's inputs are replayed: the
    scenario's sensor topics, skip announcements, episode events, actions and the recorded /clock.

    Raises:
        PlayError: Two clocks (``clock_hz`` with a bag that has /clock, replayed or excluded: the bag's stamps
            are its sim time, not the log time ``--clock`` publishes), ``sensors_only`` without a recorded
            /clock (or with /clock excluded), or a view name that the scenario does not have.
    """
    known = set(topic_counts)
    sensor_topics = {} if scenario is None else {s.topic: name for name, s in scenario.sensors.items()}
    left_out: dict[str, str] = {}
    views: set[str] = set()
    for item in exclude:
        topic = item
        if not item.startswith("/"):
            if scenario is None or item not in scenario.sensors:
                names = [] if scenario is None else list(scenario.sensors)
                raise PlayError(f"--exclude {item}: not a topic (they start with /) nor a view of the scenario "
                                f"{names}")
            topic = scenario.sensors[item].topic
        left_out[topic] = "--exclude"
        if topic in sensor_topics:
            views.add(sensor_topics[topic])
    has_clock = topic_counts.get(CLOCK_TOPIC, 0) > 0
    if clock_hz > 0 and has_clock:
        if CLOCK_TOPIC in left_out:
            raise PlayError(f"--clock with --exclude {CLOCK_TOPIC}: the bag records the simulator's {CLOCK_TOPIC} "
                            "(sim time, the time base of its stamps) and --clock would publish its log times "
                            f"(wall time): every view would be late; drop both and the recorded {CLOCK_TOPIC} "
                            "is replayed")
        raise PlayError(f"--clock: the bag has its own {CLOCK_TOPIC} ({topic_counts[CLOCK_TOPIC]} messages), which "
                        f"is replayed; two clocks on {CLOCK_TOPIC} make sim-time nodes tick twice; drop --clock "
                        f"(the recorded sim time is the right clock)")
    if sensors_only:
        if scenario is None:
            raise PlayError("--sensors-only needs the scenario (its sensor topics)")
        if not has_clock:
            raise PlayError(f"--sensors-only replays the bag's recorded {CLOCK_TOPIC} (sim time) and this bag "
                            f"has none; replay it without --sensors-only (with --clock for log-time /clock)")
        if CLOCK_TOPIC in left_out:
            raise PlayError(f"--sensors-only with --exclude {CLOCK_TOPIC}: nodes on sim time would get no clock")
        t = scenario.topics
        inputs = set(sensor_topics) | {t.skipped, t.episode, t.action, CLOCK_TOPIC}
        for topic in sorted(known - inputs):
            left_out.setdefault(topic, "--sensors-only")
    clock = "recorded" if has_clock and CLOCK_TOPIC not in left_out else ("generated" if clock_hz > 0 else "none")
    return ReplayPlan(set(left_out), left_out, views, None if scenario is None else scenario.topics.skipped, clock)


def type_mismatches(recorded: dict[str, str], scenario: Any, replayed: Iterable[str] | None = None
                    ) -> dict[str, tuple[str, str]]:
    """Topics of the scenario (its sensors and contract topics) that the bag holds in another message type than
    the scenario's nodes use: ``topic -> (recorded type, the scenario's type)``, among ``replayed`` (default all).
    The nodes subscribe with their own type, so DDS never matches such a topic to them."""
    t = scenario.topics
    want = {t.clock: "rosgraph_msgs/msg/Clock", t.observation: JOINT_STATE, t.action: JOINT_STATE,
            t.episode: EPISODE_EVENT, t.belief: BELIEF, t.reward: "geometry_msgs/msg/Vector3Stamped",
            t.skipped: "std_msgs/msg/Header", t.diagnostics: "diagnostic_msgs/msg/DiagnosticArray",
            **{s.topic: s.type for s in scenario.sensors.values()}}
    topics = set(recorded) if replayed is None else set(replayed) & set(recorded)
    return {topic: (recorded[topic], want[topic]) for topic in sorted(topics)
            if topic in want and recorded[topic] != want[topic]}


def header_frame_id(data: bytes) -> str | None:
    """The frame_id of a serialised ``std_msgs/Header`` (CDR: encapsulation, stamp, string); None if unreadable."""
    if len(data) < 16:
        return None
    order = "little" if data[1] & 1 else "big"
    n = int.from_bytes(data[12:16], order)
    if n < 1 or 16 + n > len(data):
        return None
    return data[16:16 + n - 1].decode("utf-8", "replace")


def read_bag(reader: AnyReader, exclude: Iterable[str] = (),
             drop: Callable[[BagMessage], bool] | None = None) -> Callable[[], Iterator[BagMessage]]:
    """A ``read`` callable for :class:`PlaybackSchedule` over an open ``AnyReader``.

    Excluded topics are filtered out before their messages are even read from the file; messages for which
    ``drop`` is true are read and left out.
    """
    skip = set(exclude)
    connections = [c for c in reader.connections if c.topic not in skip]

    def read() -> Iterator[BagMessage]:
        if not connections:
            return
        for conn, timestamp, data in reader.messages(connections=connections):
            msg = BagMessage(conn.topic, timestamp, bytes(data))
            if drop is None or not drop(msg):
                yield msg

    return read


# --------------------------------------------------------------------------------------------
# rclpy wiring
# --------------------------------------------------------------------------------------------
class Player:
    """Replays a bag onto the ROS graph; the rclpy node is created by :meth:`open`.

    Args:
        bag: rosbag2 directory (metadata.yaml + .mcap / .db3).
        rate, start_offset_s, loop, clock_hz: see :class:`PlaybackSchedule`.
        exclude, sensors_only: see :func:`plan_replay` (``exclude`` may name views of ``scenario``).
        scenario: Scenario YAML or :class:`f2c_ros.scenario.Scenario` (topic names; default the package's).
        qos_depth: Keep-last depth of the publishers (reliable; transient-local when every recorded
            publisher of the topic was).
        context: rclpy context (the default one when ``None``).
    """

    def __init__(
        self,
        bag: str | Path,
        *,
        rate: float = 1.0,
        start_offset_s: float = 0.0,
        exclude: Iterable[str] = (),
        loop: bool = False,
        clock_hz: float = 0.0,
        qos_depth: int = 1000,
        max_loops: int | None = None,
        context: Any = None,
        node_name: str = "f2c_player",
        sensors_only: bool = False,
        scenario: Any = None,
    ) -> None:
        self.bag = Path(bag)
        if not (self.bag / "metadata.yaml").is_file():
            raise FileNotFoundError(f"not a rosbag2 directory (no metadata.yaml): {self.bag}")
        exclude = list(exclude)
        self.qos_depth = qos_depth
        self.context = context
        self.node_name = node_name
        self.reader = AnyReader([self.bag])
        self.reader.open()
        try:
            counts: dict[str, int] = {}
            for c in self.reader.connections:
                counts[c.topic] = counts.get(c.topic, 0) + int(c.msgcount)
            scen = (_scenario(scenario, needed=sensors_only or any(not e.startswith("/") for e in exclude))
                    if sensors_only or exclude or scenario is not None else None)
            self.plan = plan_replay(counts, exclude=exclude, sensors_only=sensors_only, clock_hz=clock_hz,
                                    scenario=scen)
        except BaseException:
            self.reader.close()
            raise
        self.exclude = self.plan.exclude
        self.unknown_excludes = sorted(t for t, why in self.plan.left_out.items()
                                       if why == "--exclude" and t not in counts)
        recorded = {c.topic: c.msgtype for c in self.reader.connections}
        self.type_mismatches = ({} if scen is None else
                                type_mismatches(recorded, scen, set(recorded) - self.exclude))
        """Replayed topics recorded in another type than the scenario's nodes take (:func:`type_mismatches`)."""
        self.skips_dropped = 0
        self.schedule = PlaybackSchedule(
            self.reader.start_time,
            max(self.reader.start_time, self.reader.end_time - 1),
            rate=rate,
            start_offset_ns=round(start_offset_s * 1e9),
            exclude=self.exclude,
            loop=loop,
            clock_hz=clock_hz,
            max_loops=max_loops,
        )
        self.node: Any = None
        self.publishers: dict[str, Any] = {}
        self.clock_publisher: Any = None
        self.counts: dict[str, int] = {}
        self.clock_ticks = 0

    def _drops(self, msg: BagMessage) -> bool:
        if self.plan.drops(msg):
            self.skips_dropped += 1
            return True
        return False

    def open(self) -> Any:
        """Create the node and its publishers; returns the node."""
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosbags.interfaces import QosDurability

        self.node = Node(self.node_name, context=self.context, start_parameter_services=False)
        for conn in self.reader.connections:
            if conn.topic in self.exclude or conn.topic in self.publishers:
                continue
            offered = list(getattr(conn.ext, "offered_qos_profiles", []) or [])
            latched = bool(offered) and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=self.qos_depth,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
            )
            self.publishers[conn.topic] = self.node.create_publisher(
                get_message_class(conn.msgtype), conn.topic, qos
            )
            self.counts[conn.topic] = 0
        if self.schedule.clock_hz > 0:
            from rosgraph_msgs.msg import Clock

            self.clock_publisher = self.node.create_publisher(Clock, "/clock", 10)
        return self.node

    def wait_for_subscribers(self, timeout_s: float, stop: Callable[[], bool] = lambda: False) -> bool:
        """Wait until every publisher has at least one subscriber (or ``timeout_s`` passed)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not stop():
            if all(p.get_subscription_count() > 0 for p in self.publishers.values()):
                return True
            time.sleep(0.02)
        return all(p.get_subscription_count() > 0 for p in self.publishers.values())

    def play(self, stop: Callable[[], bool] = lambda: False) -> dict[str, int]:
        """Publish the schedule in real time (scaled by ``rate``); returns messages per topic."""
        from builtin_interfaces.msg import Time
        from rosgraph_msgs.msg import Clock

        if self.node is None:
            self.open()
        t0 = time.monotonic_ns()
        for event in self.schedule.events(read_bag(self.reader, self.exclude, self._drops)):
            if not _sleep_until(t0 + event.wall_offset_ns, stop):
                break
            if event.topic is None:
                sec, nsec = divmod(event.bag_time_ns, 1_000_000_000)
                self.clock_publisher.publish(Clock(clock=Time(sec=sec, nanosec=nsec)))
                self.clock_ticks += 1
            else:
                assert event.data is not None
                self.publishers[event.topic].publish(event.data)
                self.counts[event.topic] += 1
        return dict(self.counts)

    def finish(self, timeout_s: float = 2.0) -> None:
        """Wait (at most ``timeout_s`` in all) until subscribers acknowledged everything, clean up."""
        from rclpy.duration import Duration

        if self.node is not None:
            deadline = time.monotonic() + timeout_s
            for pub in self.publishers.values():
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    break
                pub.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))
            self.node.destroy_node()
            self.node = None
        self.reader.close()

    def summary(self) -> str:
        """Human-readable per-topic counts."""
        plan = self.plan
        lines = [f"played {sum(self.counts.values())} messages from {self.bag}"]
        lines += [f"  {topic}: {n}" for topic, n in sorted(self.counts.items())]
        lines += [f"  excluded: {topic}" for topic, why in sorted(plan.left_out.items()) if why == "--exclude"]
        rest = sorted(t for t, why in plan.left_out.items() if why == "--sensors-only")
        if rest:
            lines.append(f"  left out (--sensors-only, not inputs of the fusion): {', '.join(rest)}")
        if plan.excluded_views and plan.skipped_topic in self.counts:
            views = ", ".join(sorted(plan.excluded_views))
            lines.append(f"  left out: {self.skips_dropped} skip announcements of {views} on {plan.skipped_topic} "
                         "(an excluded sensor announces nothing)")
        for topic, (rec, want) in self.type_mismatches.items():
            lines.append(f"  {topic}: recorded as {rec}, the scenario's nodes take {want} (they did not receive it)")
        if self.clock_publisher is not None:
            lines.append(f"  /clock ticks: {self.clock_ticks} (generated from log time, --clock)")
        else:
            lines.append(f"  clock: {'the recorded ' + CLOCK_TOPIC if plan.clock == 'recorded' else 'none'}")
        return "\n".join(lines)


def _scenario(scenario: Any, needed: bool) -> Any:
    """The :class:`f2c_ros.scenario.Scenario` of ``scenario`` (a path, a Scenario or None = the default one);
    None when not ``needed`` and the default one cannot be loaded."""
    from f2c_ros.scenario import DEFAULT_SCENARIO, Scenario, load_scenario

    if isinstance(scenario, Scenario):
        return scenario
    if scenario is not None or needed:
        return load_scenario(scenario or DEFAULT_SCENARIO)
    try:
        return load_scenario(DEFAULT_SCENARIO)
    except (UserError, OSError):
        return None


def _sleep_until(deadline_ns: int, stop: Callable[[], bool]) -> bool:
    """Sleep until ``time.monotonic_ns() >= deadline_ns``; False if ``stop()`` became true."""
    while True:
        if stop():
            return False
        remaining = deadline_ns - time.monotonic_ns()
        if remaining <= 0:
            return True
        time.sleep(min(remaining / 1e9, 0.05))


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The ``f2c-play`` argument parser."""
    parser = argparse.ArgumentParser(
        prog="f2c-play",
        description="\n\n".join(textwrap.fill(p, 100) for p in (
            "Replay a rosbag2 bag (MCAP or sqlite3) with its recorded timing (log_time). Messages "
            "are published as the raw bytes that were recorded, on publishers of the recorded types.",
            "To replay a scenario run through a fresh belief node (f2c-belief), with a view dropped, use "
            "--sensors-only: only the belief node's inputs are replayed (the scenario's sensor topics, skip "
            "announcements, episode events, the recorded actions) with one clock, the bag's recorded sim "
            "/clock; what the recorded nodes computed (/f2c/belief, /diagnostics, the simulator's ground "
            "truth, ...) is left out, so nothing doubles the fresh nodes' output. Add --exclude /f2c/action "
            "when a fresh policy node answers the replayed beliefs.",
            "Clocks: a bag recorded from the simulator has its own /clock (sim time, the time base of every "
            "stamp) and it is replayed like any topic. --clock publishes the bag's log times (wall time at "
            "recording) as /clock instead, for bags without one; with a bag that has /clock it is refused "
            "(exit status 2): replayed, there would be two clocks; excluded, every stamp would be late.",
        )),
        epilog=(
            "examples:\n"
            "  f2c-play bags/run1 --sensors-only --exclude lidar   # the run through a fresh f2c-belief, lidar dead\n"
            "  f2c-play bags/run1 --sensors-only --exclude /f2c/sensors/lidar --rate 2   # the same, twice as fast\n"
            "  f2c-play bags/run1                                  # everything, as recorded\n"
            "  f2c-play bags/other --rate 2 --clock 100            # a bag without /clock: /clock at 100 Hz\n"
            "  f2c-play bags/run1 --exclude /lidar --loop          # drop a topic, forever"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("bag", type=Path, help="rosbag2 directory (with metadata.yaml)")
    parser.add_argument("-r", "--rate", type=float, default=1.0,
                        help="speed factor: 2 plays twice as fast, 0.5 half as fast (default 1)")
    parser.add_argument("--sensors-only", action="store_true",
                        help="replay only the belief node's inputs (sensor topics, skip announcements, episode "
                             "events, actions) and the bag's recorded /clock; the summary lists what was left "
                             "out")
    parser.add_argument("--scenario", type=Path, default=None, metavar="YAML",
                        help="scenario whose topics --sensors-only and view names in --exclude refer to (default "
                             "config/bipedal_ros.yaml)")
    parser.add_argument("--clock", type=float, nargs="?", const=DEFAULT_CLOCK_HZ, default=0.0, metavar="HZ",
                        help="publish /clock (rosgraph_msgs/Clock) from the bag's log time at HZ ticks per wall "
                             f"second (default {DEFAULT_CLOCK_HZ:g} when given without a value); only for bags "
                             "without a recorded /clock (refused otherwise)")
    parser.add_argument("--exclude", nargs="+", default=[], metavar="TOPIC_OR_VIEW",
                        help="topics not to replay, or view names of the scenario (their sensor topic; the view's "
                             "skip announcements are left out too: a dead sensor announces nothing)")
    parser.add_argument("-l", "--loop", action="store_true", help="start over at the end, until stopped")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                        help="skip the first S seconds of the bag")
    parser.add_argument("--qos-depth", type=int, default=1000, metavar="N",
                        help="keep-last depth of the (reliable) publishers (default 1000)")
    parser.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                        help="before playing, wait up to S seconds until every topic has a subscriber")
    return parser


def parse_args(argv: Sequence[str] | None = None, parser: argparse.ArgumentParser | None = None
               ) -> argparse.Namespace:
    """Parse and check ``f2c-play`` arguments."""
    parser = parser or build_parser()
    args = parser.parse_args(argv)
    if not args.rate > 0:
        parser.error("--rate must be > 0")
    if args.clock < 0 or args.start_offset < 0 or args.wait_for_subscribers < 0:
        parser.error("--clock, --start-offset and --wait-for-subscribers must be >= 0")
    if args.qos_depth < 1:
        parser.error("--qos-depth must be >= 1")
    if not (args.bag / "metadata.yaml").is_file():
        what = "no such file or directory" if not args.bag.exists() else "not a rosbag2 directory (no metadata.yaml)"
        exit_with_error(parser, f"{args.bag}: {what}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``f2c-play``; returns the exit status (bad input: one stderr line, status 2)."""
    parser = build_parser()
    args = parse_args(argv, parser)
    return run_command(parser, _play, args)


def _play(args: argparse.Namespace) -> int:
    ensure_ros_env()
    try:
        player = Player(args.bag, rate=args.rate, start_offset_s=args.start_offset, exclude=args.exclude,
                        loop=args.loop, clock_hz=args.clock, qos_depth=args.qos_depth,
                        sensors_only=args.sensors_only, scenario=args.scenario)
    except (UserError, ValueError, FileNotFoundError, AnyReaderError, ReaderError) as err:
        raise PlayError(f"{args.bag}: {one_line(err)}") from err
    for topic in player.unknown_excludes:
        print(f"f2c-play: warning: --exclude {topic}: no such topic in the bag", file=sys.stderr)
    for topic, (rec, want) in player.type_mismatches.items():
        print(f"f2c-play: warning: {topic} is recorded as {rec}, the scenario's nodes take {want}: they will not "
              "receive it (a bag recorded before the f2c_msgs types?)", file=sys.stderr)
    with RosSession() as ros:
        player.open()
        if args.wait_for_subscribers > 0:
            player.wait_for_subscribers(args.wait_for_subscribers, lambda: bool(ros.stop))
        print(f"f2c-play: playing {args.bag} at rate {args.rate:g}", flush=True)
        player.play(lambda: bool(ros.stop))
        player.finish()
    print(player.summary(), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Bag writer, recorder (f2c-record) and player (f2c-play).

Plain-logic tests need no ROS graph. Graph tests (fixture ``ctx``) start real rclpy processes and
are skipped unless the run is inside ``scripts/netns.sh`` (private network namespace + /dev/shm):

    source scripts/env.sh && bash scripts/netns.sh python -m pytest -q tests/test_bags.py
"""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.typesys import Stores, get_typestore

from f2c_ros.bags.bag_writer import BagExistsError, BagWriter, dump_offered_qos, recover_bag
from f2c_ros.bags.player import BagMessage, PlaybackSchedule
from f2c_ros.bags.recorder import TopicSelection, choose_subscription_qos

from .ros_helpers import (
    ROOT,
    MessageCollector,
    in_private_netns,
    node_output,
    ros_env,
    start_context,
    start_node,
    stop_node,
    wait_for_output,
    wait_for_subscribers,
    wait_until,
)
from .wire_helpers import assert_messages_canonical, read_bag_strictly

TS = get_typestore(Stores.ROS2_JAZZY)
JS = "sensor_msgs/msg/JointState"
ARR = "std_msgs/msg/Float32MultiArray"
INF = QosTime(9223372036, 854775807)


def qos(reliability: QosReliability = QosReliability.RELIABLE,
        durability: QosDurability = QosDurability.VOLATILE, depth: int = 10) -> Qos:
    return Qos(QosHistory.KEEP_LAST, depth, reliability, durability, INF, INF, QosLiveliness.AUTOMATIC, INF,
               False)


def js_cdr(i: int) -> bytes:
    """A JointState with position [i], serialised by rosbags (no rclpy)."""
    T = TS.types
    msg = T[JS](T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](i, 0), "base"), ["hip"],
                np.array([float(i)]), np.array([], dtype=np.float64), np.array([], dtype=np.float64))
    return bytes(TS.serialize_cdr(msg, JS))


def arr_cdr(i: int) -> bytes:
    T = TS.types
    msg = T[ARR](T["std_msgs/msg/MultiArrayLayout"]([], 0), np.full(8, float(i), dtype=np.float32))
    return bytes(TS.serialize_cdr(msg, ARR))


def read_counts(bag: Path) -> dict[str, int]:
    """Messages per topic as AnyReader reads them (every message deserialised)."""
    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for conn, _t, data in reader.messages():
            reader.deserialize(data, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def mcap_counts(bag: Path) -> dict[str, int]:
    """Messages per topic as the mcap library reads them (CRC-checked, decoded by mcap_ros2)."""
    counts: dict[str, int] = {}
    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        for _schema, channel, _msg, _decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def metadata(bag: Path) -> dict[str, Any]:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def metadata_topics(bag: Path) -> dict[str, dict[str, Any]]:
    return {t["topic_metadata"]["name"]: t for t in metadata(bag)["topics_with_message_count"]}


def write_sample_bag(path: Path, n: int = 20, period_ns: int = 10_000_000, **kwargs: Any) -> Path:
    with BagWriter(path, **kwargs) as bag:
        bag.add_topic("/js", JS, dump_offered_qos([qos()]))
        bag.add_topic("/arr", ARR, [qos(QosReliability.BEST_EFFORT)])
        for i in range(n):
            bag.write("/js", 1_000_000_000 + i * period_ns, js_cdr(i))
            bag.write("/arr", 1_000_000_000 + i * period_ns + 1, arr_cdr(i))
    return path


# --------------------------------------------------------------------------------------------
# BagWriter (no graph)
# --------------------------------------------------------------------------------------------
def test_bag_writer_roundtrip_metadata_and_both_readers(tmp_path: Path) -> None:
    bag = write_sample_bag(tmp_path / "bag", n=50, chunk_size=2048)
    assert sorted(p.name for p in bag.iterdir()) == ["bag.mcap", "metadata.yaml"]
    assert read_counts(bag) == {"/js": 50, "/arr": 50} == mcap_counts(bag)
    meta = metadata(bag)
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap" and meta["message_count"] == 100
    topics = metadata_topics(bag)
    assert topics["/js"]["topic_metadata"]["type"] == JS and topics["/js"]["message_count"] == 50
    assert topics["/js"]["topic_metadata"]["type_description_hash"] == TS.hash_rihs01(JS)
    assert topics["/js"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert topics["/arr"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    with AnyReader([bag]) as reader:  # data comes back byte for byte, in log_time order
        got = [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]
    assert got[0] == ("/js", 1_000_000_000, js_cdr(0)) and got[1][0] == "/arr"
    assert [t for _, t, _ in got] == sorted(t for _, t, _ in got)


def test_bag_writer_refuses_existing_bag_and_unknown_topic(tmp_path: Path) -> None:
    (tmp_path / "old").mkdir()
    with pytest.raises(BagExistsError, match="exists already"):
        BagWriter(tmp_path / "old").open()
    with BagWriter(tmp_path / "new") as bag:
        with pytest.raises(KeyError, match="add_topic"):
            bag.write("/nope", 1, b"")
        with pytest.raises(KeyError, match="not in the ROS 2 Jazzy typestore"):
            bag.add_topic("/x", "no_pkg/msg/Nothing")
    assert read_counts(tmp_path / "new") == {}


def test_open_bag_is_readable_at_every_checkpoint(tmp_path: Path) -> None:
    bag = BagWriter(tmp_path / "bag", flush_interval_s=3600).open()
    assert read_counts(bag.path) == {}  # empty, but already a valid bag
    bag.add_topic("/js", JS)
    for i in range(10):
        bag.write("/js", 10 + i, js_cdr(i))
    assert bag.pending_messages == 10 and read_counts(bag.path) == {}  # still in memory
    bag.flush()
    assert read_counts(bag.path) == {"/js": 10} == mcap_counts(bag.path)
    assert metadata_topics(bag.path)["/js"]["message_count"] == 10
    bag.close()


KILLED_WRITER = """
import os, sys, time
sys.path.insert(0, sys.argv[2])
from rosbags.typesys import Stores, get_typestore
from f2c_ros.bags.bag_writer import BagWriter
ts = get_typestore(Stores.ROS2_JAZZY)
String = ts.types["std_msgs/msg/String"]
bag = BagWriter(sys.argv[1], flush_interval_s=0.05, chunk_size=1 << 20).open()
bag.add_topic("/js", "std_msgs/msg/String")
i = 0
while True:
    bag.write("/js", 1_000 + i, bytes(ts.serialize_cdr(String(str(i)), "std_msgs/msg/String"))); i += 1
    if bag.maybe_flush() and bag.checkpoints >= 4:
        print("checkpointed", i, flush=True)
    time.sleep(0.0005)
"""


def test_sigkilled_writer_leaves_readable_bag(tmp_path: Path) -> None:
    """No ROS here: a plain writer process is SIGKILLed between checkpoints. What it wrote up to its last
    checkpoint reads back, strictly and in order, with both libraries, and metadata.yaml counts it."""
    proc = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(tmp_path / "bag"), str(ROOT)],
                            stdout=subprocess.PIPE, text=True, cwd=ROOT)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    assert line.startswith("checkpointed")
    on_disk = int(line.split()[1])  # messages written when the 4th checkpoint returned
    time.sleep(0.03)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=5)
    counts = read_counts(tmp_path / "bag")
    assert counts["/js"] >= on_disk > 0
    assert mcap_counts(tmp_path / "bag") == counts
    with AnyReader([tmp_path / "bag"]) as reader:
        got = [(t, TS.deserialize_cdr(bytes(d), c.msgtype).data) for c, t, d in reader.messages()]
    assert got == [(1_000 + i, str(i)) for i in range(counts["/js"])]  # a prefix of what was written
    info = metadata(tmp_path / "bag")
    assert metadata_topics(tmp_path / "bag")["/js"]["message_count"] == counts["/js"] == info["message_count"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == 1_000
    assert info["duration"]["nanoseconds"] == counts["/js"] - 1


def test_recover_torn_tail(tmp_path: Path) -> None:
    """A kill in the middle of a checkpoint write: recover_bag keeps every intact chunk."""
    bag = write_sample_bag(tmp_path / "bag", n=200, chunk_size=4096)
    mcap_file = bag / "bag.mcap"
    with open(mcap_file, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    last = max(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    lost = sum(int(n) for n in _chunk_message_counts(mcap_file, last))
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[: last.chunk_start_offset + last.chunk_length // 2])
    with pytest.raises(Exception, match="magic"):
        read_counts(bag)
    recovered = recover_bag(bag, tmp_path / "fixed")
    assert sum(recovered.values()) == 400 - lost > 0
    assert read_counts(tmp_path / "fixed") == recovered == mcap_counts(tmp_path / "fixed")


def _chunk_message_counts(mcap_file: Path, chunk_index: Any) -> list[int]:
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk

    with open(mcap_file, "rb") as f:
        f.seek(chunk_index.chunk_start_offset + 9)
        chunk = Chunk.read(ReadDataStream(f))
    return [sum(isinstance(r, Message) for r in breakup_chunk(chunk))]


# --------------------------------------------------------------------------------------------
# Recorder logic (no graph)
# --------------------------------------------------------------------------------------------
def test_topic_selection_and_qos_choice() -> None:
    sel = TopicSelection(topics=None, exclude=["/camera/*", "/rosout"])
    assert sel.wants("/js") and not sel.wants("/camera/rgb") and not sel.wants("/rosout")
    assert not sel.wants("/_hidden/x") and TopicSelection(include_hidden=True).wants("/_hidden/x")
    assert TopicSelection(topics=["/a"]).wants("/a") and not TopicSelection(topics=["/a"]).wants("/b")
    assert choose_subscription_qos([qos()], 1000).reliable
    mixed = choose_subscription_qos([qos(), qos(QosReliability.BEST_EFFORT)], 1000)
    assert not mixed.reliable and mixed.depth == 1000  # a best-effort writer needs a best-effort reader
    latched = [qos(durability=QosDurability.TRANSIENT_LOCAL)]
    assert choose_subscription_qos(latched).transient_local
    assert not choose_subscription_qos([*latched, qos()]).transient_local
    with pytest.raises(ValueError):
        choose_subscription_qos([qos()], 0)


def test_recorder_core_plans_from_a_fake_graph(tmp_path: Path) -> None:
    from f2c_ros.bags.recorder import PublisherInfo, RecorderCore

    graph = {"/js": [PublisherInfo(JS, qos(), TS.hash_rihs01(JS))],
             "/be": [PublisherInfo(ARR, qos(QosReliability.BEST_EFFORT))],
             "/later": [],  # a subscriber-only topic: wait for a publisher
             "/custom": [PublisherInfo("no_pkg/msg/Nothing", qos())]}
    names = [(t, [p[0].msgtype if p else ARR]) for t, p in graph.items()]
    with BagWriter(tmp_path / "bag") as bag:
        core = RecorderCore(bag, TopicSelection(), qos_depth=500, now_ns=lambda: 42)
        plans = {p.topic: p for p in core.plan(names, lambda t: graph[t])}
        assert set(plans) == {"/js", "/be"} and "/custom" in core.skipped
        assert plans["/js"].qos.reliable and not plans["/be"].qos.reliable and plans["/be"].qos.depth == 500
        assert core.plan(names, lambda t: graph[t]) == []  # nothing new
        graph["/later"] = [PublisherInfo(ARR, qos())]
        assert [p.topic for p in core.plan(names, lambda t: graph[t])] == ["/later"]
        core.on_message("/js", js_cdr(1))
        assert "/js: 1" in core.summary()
    with AnyReader([tmp_path / "bag"]) as reader:
        assert [t for _, t, _ in reader.messages()] == [42]


def test_record_cli_errors_and_help(tmp_path: Path) -> None:
    from f2c_ros.bags.recorder import parse_args

    (tmp_path / "exists").mkdir()
    with pytest.raises(SystemExit):
        parse_args(["-o", str(tmp_path / "exists"), "--all"])
    with pytest.raises(SystemExit):
        parse_args(["-o", str(tmp_path / "new")])  # neither --topics nor --all
    out = subprocess.run([sys.executable, "-m", "f2c_ros.bags.recorder", "-o", str(tmp_path / "exists"), "--all"],
                         cwd=ROOT, env=ros_env(), capture_output=True, text=True, timeout=30)
    assert out.returncode == 2 and "exists already" in out.stderr
    help_text = subprocess.run([sys.executable, "-m", "f2c_ros.bags.player", "--help"], cwd=ROOT, env=ros_env(),
                               capture_output=True, text=True, timeout=30).stdout
    assert "--rate" in help_text and "--clock" in help_text and "--exclude" in help_text


# --------------------------------------------------------------------------------------------
# Player scheduling (no graph)
# --------------------------------------------------------------------------------------------
def _bag_messages(bag: Path) -> Any:
    """A ``read`` callable for PlaybackSchedule over a bag (rosbags' AnyReader), as the player reads it."""
    def read() -> Any:
        with AnyReader([bag]) as reader:
            yield from (BagMessage(c.topic, t, bytes(d)) for c, t, d in reader.messages())
    return read


def _msgs(spec: list[tuple[str, int]]) -> Any:
    return lambda: iter(BagMessage(topic, t, b"") for topic, t in spec)


def test_schedule_rate_exclusion_and_offset() -> None:
    spec = [("/a", 1_000), ("/b", 1_500), ("/a", 2_000), ("/b", 3_000)]
    events = list(PlaybackSchedule(1_000, 3_000, rate=2.0).messages(_msgs(spec)))
    assert [(e.topic, e.wall_offset_ns) for e in events] == [("/a", 0), ("/b", 250), ("/a", 500), ("/b", 1000)]
    events = list(PlaybackSchedule(1_000, 3_000, rate=0.5, exclude={"/b"}).messages(_msgs(spec)))
    assert [(e.topic, e.wall_offset_ns) for e in events] == [("/a", 0), ("/a", 2000)]
    events = list(PlaybackSchedule(1_000, 3_000, start_offset_ns=600).messages(_msgs(spec)))
    assert [(e.topic, e.bag_time_ns, e.wall_offset_ns) for e in events] == [("/a", 2000, 400), ("/b", 3000, 1400)]
    with pytest.raises(ValueError):
        PlaybackSchedule(1_000, 3_000, rate=0)
    with pytest.raises(ValueError, match="past the end"):
        PlaybackSchedule(1_000, 3_000, start_offset_ns=5_000)


def test_schedule_loop_ordering_and_clock() -> None:
    spec = [("/a", 0), ("/b", 100), ("/a", 200)]
    sched = PlaybackSchedule(0, 200, loop=True, max_loops=3, exclude={"/b"})
    events = list(sched.messages(_msgs(spec)))
    assert [(e.loop_index, e.bag_time_ns) for e in events] == [(0, 0), (0, 200), (1, 0), (1, 200), (2, 0), (2, 200)]
    walls = [e.wall_offset_ns for e in events]
    assert walls == sorted(walls) and len(set(walls)) == len(walls)  # strictly later, never together
    assert walls[2] == 201  # the next pass starts right after the last message
    # /clock: ticks at 1e9/hz wall ns carry the bag time of that wall time, merged in order.
    sched = PlaybackSchedule(0, 2_000_000_000, rate=2.0, clock_hz=2.0)
    events = list(sched.events(_msgs([("/a", 0), ("/a", 2_000_000_000)])))
    assert [(e.is_clock, e.wall_offset_ns, e.bag_time_ns) for e in events] == [
        (True, 0, 0), (False, 0, 0), (True, 500_000_000, 1_000_000_000),
        (True, 1_000_000_000, 2_000_000_000), (False, 1_000_000_000, 2_000_000_000),
    ]
    assert PlaybackSchedule(0, 99, loop=True).bag_time_at(150) == 50


# --------------------------------------------------------------------------------------------
# Graph tests: real rclpy processes in the private namespace
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ctx() -> Any:
    if not in_private_netns():
        pytest.skip("ROS graph tests run only inside scripts/netns.sh (private network namespace)")
    import rclpy

    context = start_context()
    yield context
    rclpy.shutdown(context=context)


def _publishers(node: Any, best_effort_topic: str | None = None) -> dict[str, Any]:
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float32MultiArray

    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {"/js": node.create_publisher(JointState, "/js", reliable),
            "/arr": node.create_publisher(Float32MultiArray, "/arr", reliable)}
    if best_effort_topic:
        pubs[best_effort_topic] = node.create_publisher(
            Float32MultiArray, best_effort_topic, QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
    return pubs


@functools.cache
def _templates() -> tuple[Any, Any]:
    """The byte templates the sensor nodes publish with (their codecs' templates, f2c_ros.wire.cdr_patch): angles
    (JointState) and contacts as a headerless Float32MultiArray (the type a scenario may still give a view)."""
    from dataclasses import replace

    from f2c_ros.scenario import load_scenario
    from f2c_ros.wire import adapters
    from f2c_ros.wire.codecs import codec_for

    scen = load_scenario()
    angles = codec_for(scen.sensor("angles")).template
    contacts = codec_for(replace(scen.sensor("contacts"), type=adapters.FLOAT32_MULTI_ARRAY)).template
    assert angles is not None and contacts is not None
    return angles, contacts


def _js_values(i: int) -> np.ndarray:
    return np.array([i, -i, 0.5 * i, 1.0, 2.0], np.float32)


def _arr_values(i: int) -> np.ndarray:
    return np.array([i % 2, 1.0], np.float32)


def _publish(pubs: dict[str, Any], i: int) -> None:
    """What the nodes put on the wire (CDR bytes from their templates, as SensorNode._send publishes them): the
    angles view on /js (stamped i s), the contacts view on the others."""
    angles, contacts = _templates()
    js = angles.encode(_js_values(i), i * 1_000_000_000)
    arr = contacts.encode(_arr_values(i), 0)
    for topic, pub in pubs.items():
        pub.publish(js if topic == "/js" else arr)


def _assert_read_strictly_as_published(bag: Path, counts: dict[str, int]) -> None:
    """Every message reads strictly (rosbags, mcap_ros2, equal to rclpy), is byte for byte what a stock publisher
    sends (up to zero padding), and holds the values published (in order on the reliable topics)."""
    msgs = read_bag_strictly(bag)
    assert {t: len(v) for t, v in msgs.items()} == counts
    for ms in msgs.values():
        assert_messages_canonical(ms, zero_padding=True)
    js = msgs["/js"]
    for i, m in enumerate(js):
        np.testing.assert_array_equal(m.rosbags.position, _js_values(i))
        assert (m.rosbags.header.stamp.sec, m.rosbags.header.stamp.nanosec) == (i, 0)
    for i, m in enumerate(msgs["/arr"]):
        np.testing.assert_array_equal(m.rosbags.data, _arr_values(i))


def test_record_then_sigint(ctx: Any, tmp_path: Path) -> None:
    from rclpy.duration import Duration
    from rclpy.node import Node

    n = 400
    bag = tmp_path / "rec"
    proc = start_node("f2c_ros.bags.recorder", "-o", str(bag), "--topics", "/js", "/arr", "/be",
                      "--discovery-period", "0.2")
    node = Node("test_publisher", context=ctx)
    try:
        pubs = _publishers(node, best_effort_topic="/be")
        assert wait_for_subscribers(list(pubs.values()), timeout=15), node_output(proc)
        t0 = time.monotonic()
        for i in range(n):
            _publish(pubs, i)
            if i % 20 == 19:
                time.sleep(0.002)
        publish_s = time.monotonic() - t0
        assert all(pubs[t].wait_for_all_acked(Duration(seconds=5)) for t in ("/js", "/arr"))
        time.sleep(0.2)  # best effort has no acks
    finally:
        node.destroy_node()
    rc, out = stop_node(proc, signal.SIGINT)
    assert rc == 0, out
    assert "EventsExecutor" in out and f"/js: {n}" in out
    counts = read_counts(bag)
    assert counts["/js"] == n and counts["/arr"] == n, (counts, out)
    assert 0 < counts["/be"] <= n
    assert mcap_counts(bag) == counts
    topics = metadata_topics(bag)
    assert {t: v["message_count"] for t, v in topics.items()} == counts
    assert topics["/js"]["topic_metadata"]["type"] == JS and topics["/arr"]["topic_metadata"]["type"] == ARR
    assert topics["/js"]["topic_metadata"]["type_description_hash"] == TS.hash_rihs01(JS)
    offered = topics["/js"]["topic_metadata"]["offered_qos_profiles"][0]
    assert offered["reliability"] == "reliable" and offered["durability"] == "volatile"
    # (the graph does not carry history/depth: rosbag2 also stores what discovery reports)
    assert topics["/be"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    with AnyReader([bag]) as reader:                  # AnyReader.deserialize is strict too
        conn = next(c for c in reader.connections if c.topic == "/js")
        positions = [reader.deserialize(d, conn.msgtype).position[0] for _, _, d in reader.messages([conn])]
    assert positions == [float(i) for i in range(n)]  # in order, nothing lost or repeated
    _assert_read_strictly_as_published(bag, counts)
    print(f"recorded {sum(counts.values())} msgs, published in {publish_s:.2f} s: {counts}")


def test_record_sigkill_mid_run(ctx: Any, tmp_path: Path) -> None:
    from rclpy.node import Node

    bag = tmp_path / "killed"
    proc = start_node("f2c_ros.bags.recorder", "-o", str(bag), "--topics", "/js", "/arr",
                      "--flush-interval", "0.2", "--discovery-period", "0.2")
    node = Node("test_publisher_kill", context=ctx)
    try:
        pubs = _publishers(node)
        assert wait_for_subscribers(list(pubs.values()), timeout=15), node_output(proc)
        i = 0

        def checkpointed() -> bool:
            nonlocal i
            for _ in range(10):
                _publish(pubs, i)
                i += 1
            time.sleep(0.005)
            try:
                return metadata(bag)["message_count"] > 0
            except Exception:  # noqa: BLE001 - metadata.yaml is replaced atomically, but be lenient
                return False

        assert wait_until(checkpointed, timeout=10, period=0)
        for _ in range(20):  # keep publishing, then kill in the middle of it
            _publish(pubs, i)
            i += 1
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)
    finally:
        node.destroy_node()
    assert proc.returncode == -signal.SIGKILL
    counts = read_counts(bag)  # rosbags AnyReader opens the killed bag as it is
    assert counts["/js"] > 0 and counts["/arr"] > 0 and sum(counts.values()) <= 2 * i
    assert mcap_counts(bag) == counts  # and so does the mcap reader, CRCs checked
    assert {t: v["message_count"] for t, v in metadata_topics(bag).items()} == counts
    _assert_read_strictly_as_published(bag, counts)
    print(f"published {2 * i}, readable after SIGKILL: {counts}")


def test_player_replays_with_topic_excluded(ctx: Any, tmp_path: Path) -> None:
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float32MultiArray

    n = 30
    bag = write_sample_bag(tmp_path / "play", n=n, period_ns=20_000_000)  # 0.6 s of bag time
    with MessageCollector(ctx, {"/js": JointState, "/arr": Float32MultiArray, "/clock": Clock}) as col:
        t0 = time.monotonic()
        proc = start_node("f2c_ros.bags.player", str(bag), "--exclude", "/arr", "--rate", "2", "--clock", "50",
                          "--wait-for-subscribers", "15")
        wait_for_output(proc, "playing", timeout=20)
        rc = proc.wait(timeout=20)
        out = node_output(proc)
        col.wait_quiet(0.3, timeout=5)
        elapsed = time.monotonic() - t0
        counts = col.counts()
        positions = [m.position[0] for m in col.messages["/js"]]
        stamps = [m.clock.sec * 1_000_000_000 + m.clock.nanosec for m in col.messages["/clock"]]
        js_times = col.receive_times["/js"]
    assert rc == 0, out
    assert counts["/js"] == n and counts["/arr"] == 0, (counts, out)
    assert positions == [float(i) for i in range(n)]
    assert "excluded: /arr" in out
    # rate 2 at 50 /clock ticks per wall second: each tick (20 ms of wall time) advances the bag time by 40 ms,
    # so the 0.58 s of the bag take 15 ticks (at rate 1 they would take 30, 20 ms apart). The player publishes
    # exactly the schedule's ticks; the test's subscriber gets every one after its /clock subscription matched
    # (the player waits for subscribers of the bag's topics only), in order.
    end = 1_000_000_000 + (n - 1) * 20_000_000 + 1
    schedule = PlaybackSchedule(1_000_000_000, end, rate=2.0, clock_hz=50.0, exclude={"/arr"})
    ticks = [e.bag_time_ns for e in schedule.events(_bag_messages(bag)) if e.is_clock]
    assert ticks == [1_000_000_000 + k * 40_000_000 for k in range(15)]
    assert f"/clock ticks: {len(ticks)}" in out
    assert len(stamps) >= 5 and stamps == ticks[len(ticks) - len(stamps):], stamps
    assert len(js_times) == n  # (their receive times are not asserted: a loaded machine delays them)
    print(f"player: {counts}, clock ticks {len(stamps)}, elapsed {elapsed:.2f} s")


def test_recorded_f2c_msgs_read_from_the_bags_own_definitions(ctx: Any, tmp_path: Path) -> None:
    """The recorder (f2c-record) records the project's own types as the nodes send them: the belief (the belief
    node's CdrTemplate bytes), episode START/END events (the simulator's messages, transient-local) and a ViewState
    view (the contacts sensor's template). The bag embeds their definitions (from the ament index), and every
    message reads strictly with rosbags from the bag's own msgdefs (no f2c_msgs in its typestore beforehand) and
    with the mcap ROS 2 decoder, in this process and in one that cannot import f2c_msgs, to the values meant."""
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message, serialize_message

    from f2c_ros.scenario import load_scenario
    from f2c_ros.wire import adapters
    from f2c_ros.wire.codecs import codec_for
    from f2c_ros.wire.contract import BeliefCodec
    from f2c_ros.wire.qos import episode_qos, qos_profile

    from .wire_helpers import msg_tree, read_bag_without_project

    scen = load_scenario()
    views, n = scen.view_names, 40
    belief_tpl = BeliefCodec(24, views, scen.name).template
    contacts = scen.sensor("contacts")
    view_tpl = codec_for(contacts).template
    assert belief_tpl is not None and view_tpl is not None
    bag = tmp_path / "f2c"
    proc = start_node("f2c_ros.bags.recorder", "-o", str(bag), "--topics", "/belief", "/episode", "/contacts",
                      "--discovery-period", "0.2")
    node = Node("test_f2c_publisher", context=ctx)
    meant: dict[str, list[Any]] = {"/belief": [], "/episode": [], "/contacts": []}
    try:
        pubs = {"/belief": node.create_publisher(adapters.get_message_class(adapters.BELIEF), "/belief",
                                                 qos_profile("reliable")),
                "/episode": node.create_publisher(adapters.get_message_class(adapters.EPISODE_EVENT), "/episode",
                                                  episode_qos()),
                "/contacts": node.create_publisher(adapters.get_message_class(adapters.VIEW_STATE), "/contacts",
                                                   qos_profile("reliable"))}
        assert wait_for_subscribers(list(pubs.values()), timeout=15), node_output(proc)
        rng = np.random.default_rng(1)
        for i in range(n):
            stamp = i * 20_000_000
            if i % 20 == 0:
                msg = adapters.episode_to_msg(adapters.EpisodeEvent("start", i // 20, stamp))
                pubs["/episode"].publish(msg)
                meant["/episode"].append(msg)
            mean, var = rng.normal(size=24).astype(np.float32), np.exp(rng.normal(size=24))
            fused = rng.random(len(views)) < 0.6
            pubs["/belief"].publish(belief_tpl.encode_fields(stamp, i, i // 20, mean, var, fused))
            meant["/belief"].append(adapters.belief_to_msg(mean, var, stamp, tick=i, episode=i // 20, views=views,
                                                           fused=fused, frame_id=scen.name))
            x = (rng.random(2) < 0.5).astype(np.float32)
            pubs["/contacts"].publish(view_tpl.encode(x, stamp))
            meant["/contacts"].append(codec_for(contacts).to_msg(x, stamp))
            if i % 20 == 19:
                msg = adapters.episode_to_msg(adapters.EpisodeEvent("end", i // 20, stamp, -12.25 * (i + 1) / 7, 19))
                pubs["/episode"].publish(msg)
                meant["/episode"].append(msg)
            time.sleep(0.002)
        assert all(p.wait_for_all_acked(Duration(seconds=5)) for p in pubs.values())
    finally:
        node.destroy_node()
    rc, out = stop_node(proc, signal.SIGINT)
    assert rc == 0, out
    strict = read_bag_strictly(bag)                   # rosbags from the bag's msgdefs, mcap_ros2, rclpy: equal
    assert {t: len(v) for t, v in strict.items()} == {t: len(v) for t, v in meant.items()}, out
    for ms in strict.values():
        assert_messages_canonical(ms, zero_padding=True)
    with AnyReader([bag]) as reader:                  # the typestore comes from the bag (nothing registered first)
        assert {c.msgtype for c in reader.connections} == {adapters.BELIEF, adapters.EPISODE_EVENT,
                                                           adapters.VIEW_STATE}
        assert not [t for t in get_typestore(Stores.ROS2_JAZZY).fielddefs if t.startswith("f2c_msgs/")]
    got = read_bag_without_project(bag)               # a process without f2c_msgs or an ament index
    for topic, msgs in meant.items():
        want = [msg_tree(deserialize_message(serialize_message(m), type(m))) for m in msgs]
        assert got["rosbags"][topic] == want == got["mcap"][topic] == [msg_tree(m.rclpy) for m in strict[topic]]
    b = strict["/belief"][5].rosbags                  # the belief node's values, as meant
    np.testing.assert_array_equal(b.variance, meant["/belief"][5].variance)
    assert (b.tick, b.episode, list(b.views), b.header.frame_id) == (5, 0, views, scen.name)
    np.testing.assert_array_equal(b.fused, np.asarray(meant["/belief"][5].fused))
    ends = [m.rosbags for m in strict["/episode"] if m.rosbags.kind == 1]
    assert [(e.episode, e.steps, e.episode_return) for e in ends] == [(0, 19, -12.25 * 20 / 7),
                                                                      (1, 19, -12.25 * 40 / 7)]

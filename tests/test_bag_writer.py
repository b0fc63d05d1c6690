"""What f2c_ros.bags.bag_writer puts on disk, read by the libraries that read rosbag2 / MCAP (no ROS graph needed).

* rosbags: ``AnyReader`` opens the bag, every message deserialises strictly (typestore ``deserialize_cdr``) to
  the values written, and ``rosbags.rosbag2.Reader`` reads metadata.yaml;
* mcap: the seeking reader with CRCs checked and the ``mcap_ros2`` decoder, the stream reader front to back;
  profile ``ros2``, schemas ``ros2msg``, channels ``cdr``, log_time = receive time, publish_time = source time,
  summary CRC;
* metadata.yaml (rosbag2 version 9): counts, topics, QoS, type hashes, duration, start, files, and the same
  document in the MCAP ``rosbag2`` metadata record.

(The SIGKILL test is in test_bags.py, with the recorder's.)
"""
from __future__ import annotations

import struct
import subprocess
import sys
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Footer
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from f2c_ros.bags.bag_writer import BagWriter, dump_offered_qos, qos_profile_dicts, recover_bag
from f2c_ros.wire.codecs import codec_for

from .ros_helpers import ROOT

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
JS, ARR, STR = "sensor_msgs/msg/JointState", "std_msgs/msg/Float32MultiArray", "std_msgs/msg/String"
INF = QosTime(9223372036, 854775807)
RELIABLE = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, INF, INF,
               QosLiveliness.AUTOMATIC, INF, False)
BEST_EFFORT = RELIABLE._replace(reliability=QosReliability.BEST_EFFORT, depth=5)
T0 = 1_700_000_000_000_000_000
N = 60


def _message(topic: str, i: int) -> Any:
    if topic == "/js":
        return T[JS](T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](i, 7), "base"), ["hip", "knee"],
                     np.array([float(i), -i / 3]), np.array([], np.float64), np.array([0.5, i], np.float64))
    if topic == "/arr":
        return T[ARR](T["std_msgs/msg/MultiArrayLayout"]([], 0), np.arange(i % 7, dtype=np.float32))
    return T[STR](f"message {i} " + "x" * (i % 5))


TOPICS = {"/js": JS, "/arr": ARR, "/str": STR}


def _tree(obj: Any) -> Any:
    """A message as plain Python, whoever decoded it (rosbags dataclass or mcap_ros2 object)."""
    if isinstance(obj, (bool, int, float, str)) or obj is None:
        return obj
    if isinstance(obj, (np.ndarray, list, tuple)):
        return [_tree(x) for x in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    names = getattr(type(obj), "__dataclass_fields__", None) or getattr(type(obj), "__slots__", None) or vars(obj)
    return {n: _tree(getattr(obj, n)) for n in names if not n.startswith("_") and not n.isupper()}


def write_bag(path: Path) -> list[tuple[str, int, int, bytes]]:
    """Three topics, interleaved, several chunks; returns (topic, log_time, publish_time, data) as written."""
    written = []
    with BagWriter(path, chunk_size=1500) as bag:
        handles = {"/js": bag.add_topic("/js", JS, [RELIABLE]),
                   "/arr": bag.add_topic("/arr", ARR, dump_offered_qos([BEST_EFFORT])),
                   "/str": bag.add_topic("/str", STR)}
        for i in range(N):
            for k, topic in enumerate(TOPICS):
                log = T0 + i * 10_000_000 + k * 1000
                source = log - 250_000 - k           # publish_time: the source time, before the receive time
                data = bytes(TS.serialize_cdr(_message(topic, i), TOPICS[topic]))
                if topic == "/js":
                    bag.write(handles[topic], log, data, publish_time_ns=source)
                else:
                    bag.write(topic, log, memoryview(data), source)
                written.append((topic, log, source, data))
        assert bag.checkpoints > 3  # several chunks
    return written


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[tuple[str, int, int, bytes]]]:
    path = tmp_path_factory.mktemp("w") / "bag"
    return path, write_bag(path)


def test_rosbags_reads_every_message_strictly(bag: tuple[Path, list]) -> None:
    path, written = bag
    assert sorted(p.name for p in path.iterdir()) == ["bag.mcap", "metadata.yaml"]
    with AnyReader([path], default_typestore=TS) as reader:
        got = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
    assert got == [(topic, log, data) for topic, log, _src, data in written]  # in log_time order, byte for byte
    for topic, log, raw in got:
        strict = TS.deserialize_cdr(raw, TOPICS[topic])  # raises on a size mismatch
        i = (log - T0) // 10_000_000
        assert _tree(strict) == _tree(_message(topic, i))


def test_mcap_reader_and_ros2_decoder(bag: tuple[Path, list]) -> None:
    path, written = bag
    with open(path / "bag.mcap", "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == set(TOPICS.values())
        for name, schema in schemas.items():
            assert schema.encoding == "ros2msg"
            assert schema.data.decode() == TS.generate_msgdef(name, ros_version=2)[0]
        channels = {c.topic: c for c in summary.channels.values()}
        assert {t: summary.schemas[c.schema_id].name for t, c in channels.items()} == TOPICS
        assert {c.message_encoding for c in channels.values()} == {"cdr"}
        assert qos_profile_dicts(channels["/js"].metadata["offered_qos_profiles"]) == qos_profile_dicts([RELIABLE])
        assert channels["/js"].metadata["topic_type_hash"] == TS.hash_rihs01(JS)
        stats = summary.statistics
        assert stats is not None and stats.message_count == len(written) and stats.chunk_count == len(
            summary.chunk_indexes) > 3
        assert {channels[t].id: n for t, n in {"/js": N, "/arr": N, "/str": N}.items()} == stats.channel_message_counts
        assert (stats.message_start_time, stats.message_end_time) == (written[0][1], written[-1][1])
        got = []
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            got.append((channel.topic, message.log_time, message.publish_time, bytes(message.data)))
            i = (message.log_time - T0) // 10_000_000
            assert _tree(decoded) == _tree(_message(channel.topic, i))
    assert got == written  # log_time = receive time, publish_time = source time, data as written

    data = (path / "bag.mcap").read_bytes()
    with open(path / "bag.mcap", "rb") as f:  # front to back: every record, chunk CRCs, up to the footer
        records = list(StreamReader(f, validate_crcs=True).records)
    footer = records[-1]
    assert isinstance(footer, Footer) and footer.summary_crc != 0
    footer_fields = data[-8 - 29:-8 - 4]  # opcode + length + summary_start + summary_offset_start
    assert zlib.crc32(data[footer.summary_start:-8 - 29] + footer_fields) == footer.summary_crc
    assert struct.unpack("<BQ", footer_fields[:9]) == (0x02, 20)


def test_metadata_yaml(bag: tuple[Path, list]) -> None:
    path, written = bag
    doc = yaml.safe_load((path / "metadata.yaml").read_text())
    info = doc["rosbag2_bagfile_information"]
    start, end = written[0][1], written[-1][1]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
    assert info["message_count"] == 3 * N
    assert info["duration"] == {"nanoseconds": end - start}
    assert info["starting_time"] == {"nanoseconds_since_epoch": start}
    assert info["relative_file_paths"] == ["bag.mcap"]
    assert info["files"] == [{"path": "bag.mcap", "starting_time": {"nanoseconds_since_epoch": start},
                              "duration": {"nanoseconds": end - start}, "message_count": 3 * N}]
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert {name: t["message_count"] for name, t in topics.items()} == {"/js": N, "/arr": N, "/str": N}
    for name, t in topics.items():
        meta = t["topic_metadata"]
        assert meta["type"] == TOPICS[name] and meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == TS.hash_rihs01(TOPICS[name])
    assert topics["/js"]["topic_metadata"]["offered_qos_profiles"] == [{
        "history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile",
        "deadline": {"sec": 9223372036, "nsec": 854775807}, "lifespan": {"sec": 9223372036, "nsec": 854775807},
        "liveliness": "automatic", "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
        "avoid_ros_namespace_conventions": False}]
    assert topics["/arr"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    assert topics["/str"]["topic_metadata"]["offered_qos_profiles"] == []
    with open(path / "bag.mcap", "rb") as f:  # the MCAP's rosbag2 metadata record holds the same document
        (record,) = make_reader(f).iter_metadata()
    assert record.name == "rosbag2" and yaml.safe_load(record.metadata["serialized_metadata"]) == info
    with Reader(path) as reader:  # rosbags' rosbag2 reader parses it (QoS included)
        assert reader.message_count == 3 * N and reader.duration == end - start + 1  # rosbags counts inclusively
        assert reader.start_time == start and set(reader.topics) == set(TOPICS)
        conn = next(c for c in reader.connections if c.topic == "/js")
        assert conn.ext.offered_qos_profiles == [RELIABLE] and conn.digest == TS.hash_rihs01(JS)


def test_empty_bag_and_topic_without_messages(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "empty"):
        pass
    info = yaml.safe_load((tmp_path / "empty" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 0 and info["duration"] == {"nanoseconds": 0}
    assert info["topics_with_message_count"] == []
    bag = BagWriter(tmp_path / "quiet", flush_interval_s=3600).open()
    bag.add_topic("/str", STR)
    assert bag.maybe_flush()  # a new topic is checkpointed without waiting for a message
    with AnyReader([tmp_path / "quiet"]) as reader:
        assert [c.topic for c in reader.connections] == ["/str"] and list(reader.messages()) == []
    with open(tmp_path / "quiet" / "quiet.mcap", "rb") as f:
        assert [c.topic for c in make_reader(f, validate_crcs=True).get_summary().channels.values()] == ["/str"]
    bag.close()


def test_recover_keeps_times_topics_and_hashes(bag: tuple[Path, list], tmp_path: Path) -> None:
    path, written = bag
    assert recover_bag(path, tmp_path / "copy") == {"/js": N, "/arr": N, "/str": N}
    with open(tmp_path / "copy" / "copy.mcap", "rb") as f:
        got = [(c.topic, m.log_time, m.publish_time, bytes(m.data)) for _s, c, m in make_reader(f).iter_messages()]
    assert got == written
    info = yaml.safe_load((tmp_path / "copy" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert {t["topic_metadata"]["name"]: t["topic_metadata"]["type_description_hash"]
            for t in info["topics_with_message_count"]} == {t: TS.hash_rihs01(m) for t, m in TOPICS.items()}


def test_qos_profiles_in_every_form() -> None:
    as_dicts = qos_profile_dicts([RELIABLE, BEST_EFFORT])
    assert [d["reliability"] for d in as_dicts] == ["reliable", "best_effort"] and as_dicts[1]["depth"] == 5
    text = dump_offered_qos([RELIABLE, BEST_EFFORT])
    assert qos_profile_dicts(text) == as_dicts == qos_profile_dicts(as_dicts)
    assert yaml.safe_load(text) == as_dicts
    older = yaml.safe_dump([{**as_dicts[0], "history": 1, "reliability": 2, "durability": 1, "liveliness": 3}])
    assert qos_profile_dicts(older)[0] == {**as_dicts[0], "reliability": "best_effort",
                                                 "durability": "transient_local", "liveliness": "manual_by_topic"}
    assert dump_offered_qos([]) == "" and qos_profile_dicts("") == []
    with pytest.raises(ValueError, match="list of QoS profiles"):
        qos_profile_dicts("just a string")


def test_writer_uses_rosbags_only_for_message_definitions() -> None:
    code = ("import sys, f2c_ros.bags.bag_writer; "
            "print(sorted({m.split('.')[0] + '.' + m.split('.')[1] for m in sys.modules "
            "if m.startswith('rosbags.') and m.count('.') >= 1}))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60,
                         check=True).stdout
    used = set(eval(out))  # noqa: S307 - our own printed list
    assert "rosbags.rosbag2" not in used and "rosbags.highlevel" not in used
    assert used <= {"rosbags.typesys", "rosbags.interfaces", "rosbags.serde"}, used
    out = subprocess.run([sys.executable, "-c",
                          "import sys, f2c_ros.bags.bag_writer; print('ruamel' in str(sys.modules))"],
                         cwd=ROOT, capture_output=True, text=True, timeout=60, check=True).stdout
    assert out.strip() == "False"


def test_f2c_msgs_topics_carry_their_full_definitions_and_read_without_the_project(tmp_path: Path) -> None:
    """A bag with the project's own types (the belief as the belief node's template sends it, episode events, a
    ViewState view): each schema is the full ros2msg definition (the type, its constants, and every nested
    type it uses), the type hash is the one rosidl generated (what a graph reports), and a process that cannot
    import f2c_msgs and has no ament index reads every message with rosbags and the mcap ROS 2 decoder, from the
    bag alone, to exactly the values written."""
    import json

    from rclpy.serialization import deserialize_message, serialize_message

    from f2c_ros.scenario import load_scenario
    from f2c_ros.wire import adapters
    from f2c_ros.wire.contract import BeliefCodec

    from .wire_helpers import msg_tree, read_bag_strictly, read_bag_without_project

    scen = load_scenario()
    views = scen.view_names
    belief_tpl = BeliefCodec(24, views, scen.name).template
    contacts = scen.sensor("contacts")
    view_tpl = codec_for(contacts).template
    assert belief_tpl is not None and view_tpl is not None
    rng = np.random.default_rng(0)
    meant: dict[str, list[Any]] = {"/belief": [], "/episode": [], "/contacts": []}
    with BagWriter(tmp_path / "bag") as bag:
        for topic, msgtype in (("/belief", adapters.BELIEF), ("/episode", adapters.EPISODE_EVENT),
                               ("/contacts", adapters.VIEW_STATE)):
            bag.add_topic(topic, msgtype, [RELIABLE])
        for i in range(12):
            stamp = T0 // 1000 + i * 20_000_000
            mean, var = rng.normal(size=24).astype(np.float32), np.exp(rng.normal(size=24))
            fused = rng.random(len(views)) < 0.6
            data = belief_tpl.encode_fields(stamp, i, i // 5, mean, var, fused)
            bag.write("/belief", T0 + i * 1000, data)
            meant["/belief"].append(adapters.belief_to_msg(mean, var, stamp, tick=i, episode=i // 5, views=views,
                                                           fused=fused, frame_id=scen.name))
            x = (rng.random(2) < 0.5).astype(np.float32)
            bag.write("/contacts", T0 + i * 1000 + 1, view_tpl.encode(x, stamp))
            meant["/contacts"].append(codec_for(contacts).to_msg(x, stamp))
            if i % 5 in (0, 4):
                ev = (adapters.EpisodeEvent("start", i // 5, stamp) if i % 5 == 0 else
                      adapters.EpisodeEvent("end", i // 5, stamp, -100.0 / 3 * (i + 1), 4))
                msg = adapters.episode_to_msg(ev)
                bag.write("/episode", T0 + i * 1000 + 2, bytes(serialize_message(msg)))
                meant["/episode"].append(msg)
    path = tmp_path / "bag"
    # the schemas: full definitions (nested types, constants), the generated type hashes
    with open(path / "bag.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = {s.name: (s.encoding, s.data.decode()) for s in summary.schemas.values()}
    for msgtype in (adapters.BELIEF, adapters.EPISODE_EVENT, adapters.VIEW_STATE):
        encoding, text = schemas[msgtype]
        assert encoding == "ros2msg" and "MSG: std_msgs/Header" in text and "MSG: builtin_interfaces/Time" in text
    assert schemas[adapters.EPISODE_EVENT][1].startswith("uint8 START=0\nuint8 END=1\n")
    assert "bool[] fused" in schemas[adapters.BELIEF][1] and "float64[] variance" in schemas[adapters.BELIEF][1]
    share = Path(sys.prefix) / "share" / "f2c_msgs" / "msg"
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in
              yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"][
                  "topics_with_message_count"]}
    for topic, name in (("/belief", "Belief"), ("/episode", "EpisodeEvent"), ("/contacts", "ViewState")):
        generated = json.loads((share / f"{name}.json").read_text())["type_hashes"][0]["hash_string"]
        assert topics[topic]["type_description_hash"] == generated, topic
    # read in a process without the project: the values written
    got = read_bag_without_project(path)
    assert got["types"] == {"/belief": adapters.BELIEF, "/episode": adapters.EPISODE_EVENT,
                            "/contacts": adapters.VIEW_STATE}
    for topic, msgs in meant.items():
        want = [msg_tree(deserialize_message(serialize_message(m), type(m))) for m in msgs]
        assert got["rosbags"][topic] == want == got["mcap"][topic], topic
    first = got["rosbags"]["/belief"][0]
    assert first["views"] == views and first["header"]["frame_id"] == scen.name
    assert first["variance"] == meant["/belief"][0].variance.tolist()                     # float64, exactly
    assert [e["kind"] for e in got["rosbags"]["/episode"]] == [0, 1, 0, 1, 0]
    assert got["rosbags"]["/episode"][1]["steps"] == 4
    # and in this process, strictly, to rclpy's reading
    strict = read_bag_strictly(path)
    assert {t: len(v) for t, v in strict.items()} == {t: len(v) for t, v in meant.items()}

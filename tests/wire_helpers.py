"""What is on the wire: strict reading of bags (rosbags, mcap_ros2) and comparison of CDR bytes with what a
stock ROS 2 publisher sends (f2c_ros.wire.cdr_padding's layout: canonical length, padding positions).

Bags are read with the definitions they embed and nothing else: rosbags' ``AnyReader`` without a default
typestore (its store is built from the bag's schemas alone, so the ``f2c_msgs`` types decode as a machine without
the project would decode them) and mcap_ros2's decoder (the schemas too).

Used by the bag, template and graph tests. No ROS graph is needed for anything here.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from f2c_ros.wire import adapters
from f2c_ros.wire.cdr_padding import layout

from .msg_tree import msg_tree

TS = get_typestore(Stores.ROS2_JAZZY)
"""The stock ROS 2 Jazzy types (no f2c_msgs)."""


def typestore_with(*msgtypes: str) -> Any:
    """A fresh Jazzy typestore that also knows ``msgtypes`` (e.g. ``f2c_msgs/msg/Belief``), read from the installed
    .msg files as the bag writer reads them (:func:`f2c_ros.bags.bag_writer.load_ament_msg_types`)."""
    from f2c_ros.bags.bag_writer import load_ament_msg_types

    store = get_typestore(Stores.ROS2_JAZZY)
    for t in msgtypes:
        assert load_ament_msg_types(store, t), t
    return store


F2C_TYPES = (adapters.BELIEF, adapters.EPISODE_EVENT, adapters.VIEW_STATE)
TS_F2C = typestore_with(*F2C_TYPES)
"""Stock types + f2c_msgs: for checking bytes outside a bag."""


@dataclass
class BagMessage:
    """One recorded message, read three ways."""

    topic: str
    msgtype: str
    log_ns: int
    raw: bytes
    rosbags: Any          # rosbags' strict deserialize_cdr
    mcap: Any             # mcap_ros2's decoder
    rclpy: Any            # rclpy's deserialize_message


def read_bag_strictly(bag: Path) -> dict[str, list[BagMessage]]:
    """Every message of ``bag`` (topic -> messages in log order), deserialised with rosbags' strict
    ``deserialize_cdr`` (raises on a size mismatch: more than 3 bytes past the last field) using only the message
    definitions the bag embeds (``AnyReader`` without a default typestore: an f2c_msgs type decodes from its
    msgdef in the bag, the only place rosbags can find it), with the mcap ROS 2 decoder (CRCs checked; the bag's
    schemas) and with rclpy; asserts that the three decodings agree field for field and that both libraries see
    the same messages."""
    from rclpy.serialization import deserialize_message

    with AnyReader([bag]) as reader:
        store = reader.typestore                  # built from the bag's own schemas (an empty store + those)
        ros = [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in reader.messages()]
    decoded: dict[tuple[str, int, bytes], Any] = {}
    (path,) = Path(bag).glob("*.mcap")
    n_mcap = 0
    with open(path, "rb") as f:
        for _schema, channel, message, msg in make_reader(
                f, validate_crcs=True, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            decoded[(channel.topic, message.log_time, bytes(message.data))] = msg
            n_mcap += 1
    assert n_mcap == len(ros) == len(decoded), (n_mcap, len(ros), len(decoded))
    out: dict[str, list[BagMessage]] = {}
    for topic, msgtype, t, raw in ros:
        try:
            strict = store.deserialize_cdr(raw, msgtype)
        except Exception as err:
            raise AssertionError(f"{topic} ({msgtype}) at {t}: rosbags rejects {len(raw)} bytes: {err}") from err
        rcl = deserialize_message(raw, adapters.get_message_class(msgtype))
        m = BagMessage(topic, msgtype, t, raw, strict, decoded[(topic, t, raw)], rcl)
        tree = msg_tree(rcl)
        assert msg_tree(strict) == tree, f"{topic}: rosbags reads another message than rclpy"
        assert msg_tree(m.mcap) == tree, f"{topic}: mcap_ros2 reads another message than rclpy"
        out.setdefault(topic, []).append(m)
    return out


def padding_mask(msg: Any) -> tuple[np.ndarray, int]:
    """(bool mask of CDR alignment padding bytes, canonical length) of ``msg`` (a stock publisher's length)."""
    pad, end = layout(msg)
    mask = np.zeros(end, bool)
    mask[list(pad)] = True
    return mask, end


def assert_stock_bytes(raw: bytes, ref: bytes, msg: Any, what: str = "", zero_padding: bool = True) -> None:
    """``raw`` equals ``ref`` (a stock publisher's bytes, or rclpy's serialisation of the same message, which has
    the same bytes before its trailing ones) up to alignment padding: the canonical length, equal bytes off the
    padding, and (``zero_padding``) zeros in the padding.

    A message received from another process whose canonical length is not a multiple of 4 arrives with up to 3
    zero bytes more (RTPS pads the DATA submessage to 4 bytes, and the reader takes them as payload; the writer
    handed DDS the canonical length: a reader in the same process gets exactly that). Those are accepted.
    """
    mask, end = padding_mask(msg)
    raw_a = np.frombuffer(raw, np.uint8)
    tail = raw_a[end:]
    assert len(raw) == end or (len(raw) == end + (-end % 4) and not tail.any()), \
        f"{what}: {len(raw)} bytes, a stock publisher sends {end}"
    raw_a = raw_a[:end]
    assert len(ref) >= end, f"{what}: reference of {len(ref)} bytes, shorter than the message ({end})"
    ref_a = np.frombuffer(ref, np.uint8)[:end]
    differ = np.flatnonzero((raw_a != ref_a) & ~mask)
    assert differ.size == 0, f"{what}: bytes differ off the padding at {differ.tolist()}"
    if zero_padding:
        nonzero = np.flatnonzero(mask & (raw_a != 0))
        assert nonzero.size == 0, f"{what}: padding bytes not zero at {nonzero.tolist()}"


def assert_messages_canonical(messages: Iterable[BagMessage], zero_padding: bool = False) -> int:
    """Every message's bytes are what a stock publisher sends for it (the same bytes as rclpy's serialisation of
    the deserialised message, cut at its canonical length, up to padding). Returns how many were checked."""
    from rclpy.serialization import serialize_message

    n = 0
    for m in messages:
        assert_stock_bytes(m.raw, bytes(serialize_message(m.rclpy)), m.rclpy, f"{m.topic} at {m.log_ns}",
                           zero_padding)
        n += 1
    return n


_WITHOUT_PROJECT = r'''
import json, sys
sys.modules["f2c_msgs"] = None            # the project's interface package: not importable in this process
sys.modules["f2c_ros"] = None
import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

assert not [t for t in get_typestore(Stores.ROS2_JAZZY).fielddefs if t.startswith("f2c_msgs/")]


sys.path.insert(0, sys.argv[2])              # tests/: msg_tree imports nothing of the project
from msg_tree import msg_tree as tree

bag = sys.argv[1]
out = {"rosbags": {}, "mcap": {}, "types": {}, "schemas": {}}
with AnyReader([__import__("pathlib").Path(bag)]) as reader:      # no default typestore: the bag's msgdefs only
    for c in reader.connections:
        out["types"][c.topic] = c.msgtype
    for c, t, raw in reader.messages():
        out["rosbags"].setdefault(c.topic, []).append(tree(reader.deserialize(raw, c.msgtype)))
(path,) = __import__("pathlib").Path(bag).glob("*.mcap")
with open(path, "rb") as f:
    for schema, channel, _m, msg in make_reader(f, validate_crcs=True,
                                                  decoder_factories=[DecoderFactory()]).iter_decoded_messages():
        out["mcap"].setdefault(channel.topic, []).append(tree(msg))
        out["schemas"][schema.name] = [schema.encoding, schema.data.decode()]
print(json.dumps(out))
'''


def read_bag_without_project(bag: Path) -> dict[str, Any]:
    """Read ``bag`` in a fresh process that cannot import ``f2c_msgs`` (nor ``f2c_ros``) and has no ament index
    (``AMENT_PREFIX_PATH`` unset): rosbags' ``AnyReader`` without a default typestore and the mcap ROS 2 decoder,
    from the definitions the bag embeds alone. Returns ``{"rosbags": {topic: [message tree]}, "mcap": {...},
    "types": {topic: msgtype}, "schemas": {msgtype: [encoding, text]}}`` (trees as :func:`msg_tree` makes them)."""
    import json
    import os
    import subprocess
    import sys
    import tempfile

    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "PYTHONPATH", "CMAKE_PREFIX_PATH")}
    with tempfile.TemporaryDirectory() as cwd:       # not the checkout: its f2c_msgs/ folder is not on the path
        r = subprocess.run([sys.executable, "-c", _WITHOUT_PROJECT, str(Path(bag).resolve()),
                            str(Path(__file__).resolve().parent)], cwd=cwd, env=env,
                           capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout)

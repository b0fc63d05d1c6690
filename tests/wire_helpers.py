"""What is on the wire: strict reading of bags (rosbags, mcap_ros2) and comparison of CDR bytes with what a
stock ROS 2 publisher sends (f2c_ros.cdr_padding's layout: canonical length, padding positions).

Used by the bag, template and graph tests. No ROS graph is needed for anything here.
"""
from __future__ import annotations

import array
import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from f2c_ros import adapters
from f2c_ros.cdr_padding import layout

TS = get_typestore(Stores.ROS2_JAZZY)


def msg_tree(obj: Any) -> Any:
    """A message as nested plain Python (dicts of fields, lists of numbers), whoever decoded it: rclpy,
    rosbags or mcap_ros2. Two decodings of the same bytes give equal trees."""
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, (np.generic,)):
        return obj.item()
    if isinstance(obj, (bytes, bytearray, memoryview)):
        return list(bytes(obj))
    if isinstance(obj, (np.ndarray, array.array)):
        return np.asarray(obj).tolist()
    if isinstance(obj, (list, tuple)):
        return [msg_tree(x) for x in obj]
    if hasattr(type(obj), "get_fields_and_field_types"):          # rclpy (an octet field is bytes of 1)
        types = obj.get_fields_and_field_types()
        return {n: (getattr(obj, n)[0] if t == "octet" else msg_tree(getattr(obj, n))) for n, t in types.items()}
    if dataclasses.is_dataclass(obj):                                # rosbags (constants are fields too)
        names = [f.name for f in dataclasses.fields(obj) if not f.name.startswith("_") and not f.name.isupper()]
    else:                                                            # mcap_ros2 (dynamic classes with slots)
        names = [s for s in getattr(type(obj), "__slots__", ()) if not s.startswith("_") and not s.isupper()]
        if not names:
            names = [k for k in vars(obj) if not k.startswith("_") and not k.isupper()]
    return {n: msg_tree(getattr(obj, n)) for n in names}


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
    ``deserialize_cdr`` (raises on a size mismatch: more than 3 bytes past the last field), with the mcap ROS 2
    decoder (CRCs checked) and with rclpy; asserts that the three decodings agree field for field and that both
    libraries see the same messages."""
    from rclpy.serialization import deserialize_message

    with AnyReader([bag], default_typestore=TS) as reader:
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
            strict = TS.deserialize_cdr(raw, msgtype)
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

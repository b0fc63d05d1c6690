"""Checks every contract codec's test runs (tests/test_contract_*.py; the codecs: f2c_ros/wire/contract/): the wire
(what ``encode`` returns is what a stock publisher sends for ``to_msg``'s message, up to CDR padding, and strict
readers accept it) and the two read paths (raw bytes, fast or deserialised, and message objects give the same
values as ``from_msg``). No ROS graph."""
from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from f2c_ros.wire.cdr_padding import canonical_bytes
from f2c_ros.wire.message_types import AdapterError

from .msg_tree import msg_tree
from .wire_helpers import TS_F2C, assert_stock_bytes


def tree(value: Any) -> Any:
    """A decoded value as plain Python (arrays with their dtype), to compare two reads."""
    if isinstance(value, np.ndarray):
        return (str(value.dtype), value.tolist())
    if isinstance(value, tuple):
        return tuple(tree(v) for v in value)
    if hasattr(value, "__dataclass_fields__"):
        return {k: tree(getattr(value, k)) for k in value.__dataclass_fields__}
    return value


def reason(fn: Any, *args: Any, **kwargs: Any) -> str:
    """The :class:`AdapterError` reason ``fn`` raises."""
    with pytest.raises(AdapterError) as info:
        fn(*args, **kwargs)
    assert str(info.value)
    return info.value.reason


def check_wire(sent: Any, msg: Any, msgtype: str, what: str) -> bytes:
    """``sent`` (what ``encode`` returned) is what a stock publisher sends for ``msg``: CDR bytes equal to the
    canonical serialisation (rclpy's up to the padding, zeros there, nothing past the last field), or the message
    itself (rclpy serialises it). The bytes read strictly with rosbags as ``msg``. Returns the bytes."""
    ref = bytes(serialize_message(msg))
    if isinstance(sent, bytes):
        assert sent == canonical_bytes(msg, ref), f"{what}: not the canonical CDR of the message"
        assert_stock_bytes(sent, ref, msg, what)
        data = sent
    else:
        assert sent == msg, f"{what}: another message than to_msg's"
        data = canonical_bytes(msg, ref)
    assert msg_tree(TS_F2C.deserialize_cdr(data, msgtype)) == msg_tree(msg)          # strict: no size mismatch
    assert deserialize_message(data, type(msg)) == deserialize_message(ref, type(msg))
    return data


def check_reads(fast: Any, slow: Any, msg: Any, fast_reads_raw: bool) -> Any:
    """Every read of ``msg`` gives ``from_msg``'s values: raw canonical bytes and rclpy's own serialisation (fast
    codec: its raw path when it has one, ``checked``; slow codec: deserialised), and the message object. Returns
    the values."""
    want = tree(slow.from_msg(deserialize_message(serialize_message(msg), type(msg))))
    ref = bytes(serialize_message(msg))
    for data in (canonical_bytes(msg, ref), ref):
        for codec in (fast, slow):
            values, stamp, checked = codec.decode(data)
            assert tree((values, stamp)) == want
            assert checked == (codec is fast and fast_reads_raw)
    values, stamp, checked = fast.decode(msg)
    assert tree((values, stamp)) == want and not checked
    return values

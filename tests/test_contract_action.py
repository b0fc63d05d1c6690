"""The action codec (f2c_ros/wire/contract/action.py): round trip, hostile messages refused and counted, and the
fast paths (template bytes, raw read) equal to the slow ones and to what a stock publisher sends."""
from __future__ import annotations

import numpy as np
from rclpy.serialization import serialize_message

from f2c_ros.wire.contract import ACTION_NAMES, ActionCodec, BeliefCodec
from f2c_ros.wire.message_types import JOINT_STATE

from .contract_checks import check_reads, check_wire, reason

STAMP = 1_234_567_890_123
JUNCTIONS = ("1", "2", "5", "6")


def _actions(n: int = 10):
    rng = np.random.default_rng(0)
    for k in range(n):
        yield rng.uniform(-1, 1, 4).astype(np.float32), k * 987_654_321_987 + 5


def test_round_trip():
    codec = ActionCodec()
    assert codec.names == ACTION_NAMES and codec.type == JOINT_STATE and codec.encodes_raw and codec.decodes_raw
    for a, stamp in _actions():
        msg = codec.to_msg(a, stamp)
        assert list(msg.name) == list(ACTION_NAMES) and msg.header.frame_id == ""
        got, got_stamp = codec.from_msg(msg)
        np.testing.assert_array_equal(got, a)
        assert got.dtype == np.float32 and got_stamp == stamp
        values, s, checked = codec.decode(codec.encode(a, stamp))          # what the policy node publishes
        np.testing.assert_array_equal(values, a)
        assert s == stamp and checked
    assert codec.rejected == {} and codec.slow_encodes == codec.slow_decodes == 0


def test_a_multi_discrete_action_is_read_as_sent():
    """float64 as sent (SUMO's phases): 1.0000001 stays what it is (the simulator refuses it), on both paths."""
    class Spec:
        names, discrete = JUNCTIONS, True

    codec = ActionCodec.for_spec(Spec())
    assert codec.dtype == np.float64
    msg = codec.to_msg([3, 0, 2, 1], STAMP)
    msg.effort[1] = 1.0000001
    for data in (bytes(serialize_message(msg)), msg):
        values, _, _ = codec.decode(data)
        assert values.dtype == np.float64 and values[1] == 1.0000001
    msg.name = ["6", "5", "2", "1"]                                          # named in another order: reordered
    assert codec.decode(bytes(serialize_message(msg)))[0].tolist() == [1.0, 2.0, 1.0000001, 3.0]


def test_fast_paths_equal_the_slow_paths_and_a_stock_publisher():
    fast, slow = ActionCodec(), ActionCodec(fast=False)
    assert not slow.encodes_raw and not slow.decodes_raw and slow.template is None
    for a, stamp in _actions():
        msg = fast.to_msg(a, stamp)
        check_wire(fast.encode(a, stamp), msg, JOINT_STATE, "action")
        check_wire(slow.encode(a, stamp), msg, JOINT_STATE, "action (slow)")
        check_reads(fast, slow, msg, fast_reads_raw=True)
    assert fast.slow_encodes == 0 and slow.slow_encodes == 10
    assert fast.slow_decodes == 0 and slow.slow_decodes == 20


def test_hostile_messages_are_refused_and_counted():
    codec = ActionCodec()
    a = np.array([0.1, -0.2, 0.3, -0.4], np.float32)
    # wrong length: never encoded; received, refused (raw and message)
    assert reason(codec.encode, a[:3], STAMP) == "wrong_length"
    longer = ActionCodec((*ACTION_NAMES, "extra")).to_msg(np.zeros(5), STAMP)
    assert reason(codec.decode, bytes(serialize_message(longer))) == "wrong_length"
    longer.name = list(ACTION_NAMES)                                    # four names, five values
    assert reason(codec.decode, longer) == "wrong_length"
    # NaN / Inf: never encoded; received, refused by the fast path and the slow one alike
    assert reason(codec.encode, [0.0, np.nan, 0.0, 0.0], STAMP) == "non_finite"
    data = bytearray(codec.encode(a, STAMP))
    (offset, _, dtype), *_ = codec.template.runs("values")
    data[offset:offset + 8] = np.asarray([np.inf], dtype).tobytes()
    assert reason(codec.decode, bytes(data)) == "non_finite"                                  # fast path
    assert reason(ActionCodec(fast=False).decode, bytes(data)) == "non_finite"               # slow path
    # other names, another type
    named = codec.to_msg(a, STAMP)
    named.name = ["a", "b", "c", "d"]
    assert reason(codec.decode, bytes(serialize_message(named))) == "wrong_names"
    assert reason(codec.decode, BeliefCodec().to_msg(np.zeros(2), np.ones(2), STAMP)) == "wrong_type"
    # bad stamps: never encoded; received (before 0, nanosec >= 1e9), refused on both paths
    assert reason(codec.encode, a, -1) == "bad_stamp"
    assert reason(codec.encode, a, (1 << 31) * 1_000_000_000) == "bad_stamp"
    for sec, nanosec in ((-1, 0), (3, 1_500_000_000)):
        msg = codec.to_msg(a, STAMP)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        assert reason(codec.decode, bytes(serialize_message(msg))) == "bad_stamp"              # fast path
        assert reason(codec.decode, msg) == "bad_stamp"
    # garbage bytes: not an AdapterError (callers count them as malformed)
    try:
        codec.decode(b"\x00\x01\x00\x00" + b"\xff" * 3)
    except Exception as err:  # noqa: BLE001 - rclpy raises its own error types
        assert not hasattr(err, "reason")
    else:
        raise AssertionError("garbage bytes decoded")
    assert codec.rejected == {"wrong_length": 3, "non_finite": 2, "wrong_names": 1, "wrong_type": 1, "bad_stamp": 6}

"""The reward codec (f2c_ros/wire/contract/reward.py): round trip, hostile messages refused and counted, and what it
sends is what a stock publisher sends (the message; no raw fast path), read alike raw and as an object."""
from __future__ import annotations

import numpy as np
from rclpy.serialization import serialize_message

from f2c_ros.wire.contract import RewardCodec, RewardSample
from f2c_ros.wire.message_types import VECTOR3_STAMPED

from .contract_checks import check_reads, check_wire, reason

SAMPLES = [(-0.25, -3.5, True, 80_000_000), (1.0, 1.0, False, 0), (0.0, 0.0, False, 2**31 * 1_000_000_000 - 1)]


def test_round_trip():
    codec = RewardCodec()
    for r, ret, done, stamp in SAMPLES:
        msg = codec.to_msg(r, ret, done, stamp)
        assert (msg.vector.x, msg.vector.y, msg.vector.z) == (r, ret, 1.0 if done else 0.0)
        got, s = codec.from_msg(msg)
        assert got == RewardSample(r, ret, done, stamp) and s == stamp
        assert codec.decode(bytes(serialize_message(codec.encode(r, ret, done, stamp))))[0] == got
    assert codec.rejected == {} and not codec.encodes_raw and not codec.decodes_raw


def test_what_it_sends_is_a_stock_message_and_reads_alike():
    codec, slow = RewardCodec(), RewardCodec(fast=False)
    for sample in SAMPLES:
        msg = codec.to_msg(*sample)
        check_wire(codec.encode(*sample), msg, VECTOR3_STAMPED, "reward")
        check_reads(codec, slow, msg, fast_reads_raw=False)


def test_hostile_messages_are_refused_and_counted():
    codec = RewardCodec()
    for bad in (np.nan, np.inf):
        assert reason(codec.encode, bad, 0.0, False, 5) == "non_finite"
        assert reason(codec.encode, 0.0, bad, False, 5) == "non_finite"
        msg = codec.to_msg(0.0, 0.0, False, 5)
        msg.vector.z = bad
        assert reason(codec.decode, bytes(serialize_message(msg))) == "non_finite"
    from std_msgs.msg import Header

    assert reason(codec.decode, Header()) == "wrong_type"
    assert reason(codec.encode, 0.0, 0.0, False, -1) == "bad_stamp"
    assert reason(codec.encode, 0.0, 0.0, False, (1 << 31) * 1_000_000_000) == "bad_stamp"
    for sec, nanosec in ((-1, 0), (3, 1_500_000_000)):
        msg = codec.to_msg(0.0, 0.0, False, 5)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        assert reason(codec.decode, bytes(serialize_message(msg))) == "bad_stamp"
        assert reason(codec.decode, msg) == "bad_stamp"
    assert codec.rejected == {"non_finite": 6, "wrong_type": 1, "bad_stamp": 6}

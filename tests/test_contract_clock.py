"""The clock codec (f2c_ros/wire/contract/clock.py): round trip, hostile messages refused and counted, and what it
sends is what a stock publisher sends (the message; no raw fast path), read alike raw and as an object."""
from __future__ import annotations

from rclpy.serialization import serialize_message

from f2c_ros.wire.contract import ClockCodec, SkipCodec
from f2c_ros.wire.message_types import CLOCK

from .contract_checks import check_reads, check_wire, reason

STAMPS = (0, 20_000_000, 3_000_000_007, 2**31 * 1_000_000_000 - 1)


def test_round_trip():
    codec = ClockCodec()
    for t in STAMPS:
        msg = codec.encode(t)
        assert codec.from_msg(msg) == (t, t)
        assert codec.decode(bytes(serialize_message(msg))) == (t, t, False)
    assert codec.rejected == {} and not codec.encodes_raw and not codec.decodes_raw


def test_what_it_sends_is_a_stock_message_and_reads_alike():
    codec, slow = ClockCodec(), ClockCodec(fast=False)
    for t in STAMPS:
        msg = codec.to_msg(t)
        check_wire(codec.encode(t), msg, CLOCK, "clock")
        check_reads(codec, slow, msg, fast_reads_raw=False)


def test_hostile_messages_are_refused_and_counted():
    codec = ClockCodec()
    assert reason(codec.decode, SkipCodec("lidar").to_msg(5)) == "wrong_type"
    assert reason(codec.encode, -1) == "bad_stamp"
    assert reason(codec.encode, (1 << 31) * 1_000_000_000) == "bad_stamp"
    for sec, nanosec in ((-1, 0), (3, 1_500_000_000)):
        msg = codec.to_msg(5)
        msg.clock.sec, msg.clock.nanosec = sec, nanosec
        assert reason(codec.decode, bytes(serialize_message(msg))) == "bad_stamp"
        assert reason(codec.decode, msg) == "bad_stamp"
    assert codec.rejected == {"wrong_type": 1, "bad_stamp": 6}

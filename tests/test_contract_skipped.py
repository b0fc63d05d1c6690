"""The skip codec (f2c_ros/wire/contract/skipped.py): round trip, hostile messages refused and counted, and what it
sends is what a stock publisher sends (the header the view's message would have carried), read alike raw and as an
object."""
from __future__ import annotations

import numpy as np
from rclpy.serialization import serialize_message

from f2c_ros.scenario import DEFAULT_SCENARIO, load_scenario
from f2c_ros.wire.codecs import codec_for
from f2c_ros.wire.contract import ClockCodec, SkipCodec
from f2c_ros.wire.message_types import HEADER

from .contract_checks import check_reads, check_wire, reason

SCEN = load_scenario(DEFAULT_SCENARIO)


def test_round_trip_and_the_header_the_view_would_have_carried():
    reader = SkipCodec()
    for view in SCEN.view_names:
        codec = SkipCodec(view)
        for stamp in (0, 120_000_000, 2**31 * 1_000_000_000 - 1):
            msg = codec.encode(stamp)
            assert reader.from_msg(msg) == (view, stamp)
            assert reader.decode(bytes(serialize_message(msg))) == (view, stamp, False)
            spec = SCEN.sensor(view)
            assert msg == codec_for(spec).to_msg(np.zeros(spec.view.size), stamp).header
    assert reader.rejected == {} and not reader.encodes_raw


def test_what_it_sends_is_a_stock_message_and_reads_alike():
    codec, slow = SkipCodec("lidar"), SkipCodec(fast=False)
    for stamp in (0, 5, 987_654_321_987):
        msg = codec.to_msg(stamp)
        check_wire(codec.encode(stamp), msg, HEADER, "skipped")
        check_reads(SkipCodec(), slow, msg, fast_reads_raw=False)


def test_hostile_messages_are_refused_and_counted():
    from std_msgs.msg import Header

    codec = SkipCodec()
    assert reason(codec.encode, 5) == "bad_frame_id"                        # a reader's codec names no view
    assert reason(codec.decode, Header()) == "bad_frame_id"
    assert reason(codec.decode, bytes(serialize_message(Header()))) == "bad_frame_id"
    assert reason(codec.decode, ClockCodec().to_msg(0)) == "wrong_type"
    lidar = SkipCodec("lidar")
    assert reason(lidar.encode, -1) == "bad_stamp"
    assert reason(lidar.encode, (1 << 31) * 1_000_000_000) == "bad_stamp"
    for sec, nanosec in ((-1, 0), (3, 1_500_000_000)):
        msg = lidar.to_msg(5)
        msg.stamp.sec, msg.stamp.nanosec = sec, nanosec
        assert reason(codec.decode, bytes(serialize_message(msg))) == "bad_stamp"
        assert reason(codec.decode, msg) == "bad_stamp"
    assert codec.rejected == {"bad_frame_id": 3, "wrong_type": 1, "bad_stamp": 4}
    assert lidar.rejected == {"bad_stamp": 2}

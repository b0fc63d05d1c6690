"""The episode codec (f2c_ros/wire/contract/episode.py): round trip, hostile messages refused and counted, and what
it sends is what a stock publisher sends (the message; no raw fast path), read alike raw and as an object."""
from __future__ import annotations

import numpy as np
from rclpy.serialization import serialize_message

from f2c_ros.wire.contract import EpisodeCodec, EpisodeEvent
from f2c_ros.wire.message_types import EPISODE_EVENT

from .contract_checks import check_reads, check_wire, reason

EVENTS = [EpisodeEvent("start", 0, 0), EpisodeEvent("end", 0, 20_000_000, -12.25, 1),
          EpisodeEvent("start", 7, 2**31 * 1_000_000_000 - 1), EpisodeEvent("end", 2**32 - 1, 5, 1e300, 2**32 - 1)]


def test_round_trip():
    codec = EpisodeCodec()
    cls = codec.message_class
    for ev in EVENTS:
        msg = codec.to_msg(ev)
        assert msg.kind == (cls.START if ev.kind == "start" else cls.END)
        got, stamp = codec.from_msg(msg)
        assert got == ev and stamp == ev.stamp_ns
        assert codec.decode(bytes(serialize_message(codec.encode(ev))))[:2] == (ev, ev.stamp_ns)
    start = codec.to_msg(EpisodeEvent("start", 3, 5))
    assert (start.episode_return, start.steps) == (0.0, 0)
    assert codec.rejected == {} and not codec.encodes_raw and not codec.decodes_raw


def test_what_it_sends_is_a_stock_message_and_reads_alike():
    codec, slow = EpisodeCodec(), EpisodeCodec(fast=False)
    for ev in EVENTS:
        msg = codec.to_msg(ev)
        check_wire(codec.encode(ev), msg, EPISODE_EVENT, "episode")
        check_reads(codec, slow, msg, fast_reads_raw=False)
    assert codec.slow_encodes == len(EVENTS) and codec.slow_decodes == 2 * len(EVENTS)


def test_hostile_messages_are_refused_and_counted():
    codec = EpisodeCodec()
    cls = codec.message_class
    assert reason(codec.encode, EpisodeEvent("restart", 3, 0)) == "bad_kind"
    assert reason(codec.decode, cls(kind=7, episode=3)) == "bad_kind"
    for ret in (np.nan, np.inf):
        assert reason(codec.encode, EpisodeEvent("end", 3, 0, ret, 10)) == "non_finite"
        assert reason(codec.decode, bytes(serialize_message(cls(kind=cls.END, episode=3, episode_return=ret)))) \
            == "non_finite"
    assert reason(codec.encode, EpisodeEvent("end", 3, 0, None, 10)) == "non_finite"
    assert reason(codec.encode, EpisodeEvent("end", 3, 0, 1.0, -1)) == "wrong_type"
    assert reason(codec.encode, EpisodeEvent("start", 2**32, 0)) == "wrong_type"
    from std_msgs.msg import Header

    assert reason(codec.decode, Header(frame_id="start 3")) == "wrong_type"            # the old encoding
    assert reason(codec.encode, EpisodeEvent("start", 1, -1)) == "bad_stamp"
    assert reason(codec.encode, EpisodeEvent("start", 1, (1 << 31) * 1_000_000_000)) == "bad_stamp"
    for sec, nanosec in ((-1, 0), (3, 1_500_000_000)):
        msg = codec.to_msg(EpisodeEvent("start", 1, 5))
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        assert reason(codec.decode, bytes(serialize_message(msg))) == "bad_stamp"
        assert reason(codec.decode, msg) == "bad_stamp"
    assert codec.rejected == {"bad_kind": 2, "non_finite": 5, "wrong_type": 3, "bad_stamp": 6}

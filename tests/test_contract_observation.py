"""The observation codec (f2c_ros/wire/contract/observation.py): round trip, hostile messages refused and counted,
the fast paths equal to the slow ones and to what a stock publisher sends, and a codec of any size (the sensors')
learning the fast read from the first observation of a size."""
from __future__ import annotations

import numpy as np
from rclpy.serialization import serialize_message

from f2c_ros.wire.contract import ObservationCodec
from f2c_ros.wire.message_types import JOINT_STATE

from .contract_checks import check_reads, check_wire, reason

N = 24


def _observations(n: int = 10, size: int = N):
    rng = np.random.default_rng(1)
    for k in range(n):
        yield rng.normal(0, 5, size).astype(np.float32), k * 987_654_321_987 + 5


def test_round_trip():
    codec = ObservationCodec(N)
    assert codec.encodes_raw and codec.decodes_raw and codec.type == JOINT_STATE
    for obs, stamp in _observations():
        msg = codec.to_msg(obs, stamp)
        assert list(msg.name) == [] and msg.header.frame_id == ""
        got, got_stamp = codec.from_msg(msg)
        np.testing.assert_array_equal(got, obs)
        assert got.dtype == np.float32 and got_stamp == stamp
        values, s, checked = codec.decode(codec.encode(obs, stamp))
        np.testing.assert_array_equal(values, obs)
        assert s == stamp and checked
    assert codec.rejected == {}


def test_fast_paths_equal_the_slow_paths_and_a_stock_publisher():
    fast, slow = ObservationCodec(N), ObservationCodec(N, fast=False)
    anysize = ObservationCodec()                                  # the simulator's: any size, messages built
    assert not anysize.encodes_raw and not slow.decodes_raw
    for obs, stamp in _observations():
        msg = fast.to_msg(obs, stamp)
        check_wire(fast.encode(obs, stamp), msg, JOINT_STATE, "observation")
        check_wire(anysize.encode(obs, stamp), msg, JOINT_STATE, "observation (any size)")
        check_reads(fast, slow, msg, fast_reads_raw=True)
    assert fast.slow_encodes == 0 and anysize.slow_encodes == 10 and slow.slow_decodes == 20


def test_any_size_learns_the_fast_read():
    codec = ObservationCodec()
    assert codec.decodes_raw and codec.size is None
    sent = [bytes(serialize_message(codec.to_msg(o, s))) for o, s in _observations(5)]
    assert [codec.decode(d)[2] for d in sent] == [False, True, True, True, True] and codec.slow_decodes == 1
    (o, s), = _observations(1, N - 1)
    other = bytes(serialize_message(codec.to_msg(o, s)))
    assert [codec.decode(other)[2] for _ in range(2)] == [False, True]      # a new size: learnt
    named = codec.to_msg(o, s)
    named.name = [f"j{i}" for i in range(N - 1)]                            # another layout: the slow way
    got, stamp, checked = codec.decode(bytes(serialize_message(named)))
    np.testing.assert_array_equal(got, o)
    assert not checked and stamp == s and codec.slow_decodes == 3


def test_hostile_messages_are_refused_and_counted():
    codec = ObservationCodec(N)
    obs = np.zeros(N, np.float32)
    assert reason(codec.encode, obs[:-1], 5) == "wrong_length"
    assert reason(codec.decode, bytes(serialize_message(ObservationCodec().to_msg(obs[:-1], 5)))) == "wrong_length"
    assert reason(codec.decode, ObservationCodec().to_msg(np.zeros(N + 1), 5)) == "wrong_length"
    bad = obs.copy()
    bad[2] = np.nan
    assert reason(codec.encode, bad, 5) == "non_finite"
    data = bytearray(codec.encode(obs, 5))
    (offset, _, dtype), *_ = codec.template.runs("values")
    data[offset:offset + 8] = np.asarray([-np.inf], dtype).tobytes()
    assert reason(codec.decode, bytes(data)) == "non_finite"                                   # fast path
    assert reason(ObservationCodec(N, fast=False).decode, bytes(data)) == "non_finite"        # slow path
    from std_msgs.msg import Header

    assert reason(codec.decode, Header()) == "wrong_type"
    assert reason(codec.encode, obs, -1) == "bad_stamp"
    assert reason(codec.encode, obs, (1 << 31) * 1_000_000_000) == "bad_stamp"
    for sec, nanosec in ((-1, 0), (3, 1_500_000_000)):
        msg = codec.to_msg(obs, 5)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        assert reason(codec.decode, bytes(serialize_message(msg))) == "bad_stamp"                # fast path
        assert reason(codec.decode, msg) == "bad_stamp"
    assert codec.rejected == {"wrong_length": 3, "non_finite": 2, "wrong_type": 1, "bad_stamp": 6}

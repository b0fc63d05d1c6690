"""The belief codec (f2c_ros/wire/contract/belief.py): round trip, hostile messages refused and counted, the fast
paths (template bytes, raw read of every field) equal to the slow ones and to what a stock publisher sends, and a
codec of an open layout (the policy node's) learning the fast read from the first belief of a layout."""
from __future__ import annotations

import numpy as np
from rclpy.serialization import serialize_message

from f2c_ros.scenario import DEFAULT_SCENARIO, load_scenario
from f2c_ros.wire.contract import ActionCodec, BeliefCodec, BeliefSample
from f2c_ros.wire.message_types import BELIEF

from .contract_checks import check_reads, check_wire, reason, tree
from .ros_helpers import random_belief

SCEN = load_scenario(DEFAULT_SCENARIO)
VIEWS, NAME, D = SCEN.view_names, SCEN.name, 24


def _beliefs(n: int = 20):
    rng = np.random.default_rng(3)
    for k in range(n):
        mean, var, stamp = random_belief(rng, D)
        fused = rng.random(len(VIEWS)) < 0.5
        yield mean, var, stamp, dict(tick=int(rng.integers(0, 2**64, dtype=np.uint64)),
                                     episode=int(rng.integers(0, 2**32)), fused=fused if k else None)


def test_round_trip():
    codec = BeliefCodec(D, VIEWS, NAME)
    assert codec.fixed_layout and codec.encodes_raw and codec.decodes_raw and codec.type == BELIEF
    for mean, var, stamp, kw in _beliefs():
        msg = codec.to_msg(mean, var, stamp, **kw)
        b, got_stamp = codec.from_msg(msg)
        assert isinstance(b, BeliefSample) and got_stamp == b.stamp_ns == stamp
        np.testing.assert_array_equal(b.mean, mean)
        np.testing.assert_array_equal(b.variance, var)                      # float64, bit for bit
        assert b.mean.dtype == np.float32 and b.variance.dtype == np.float64
        assert (b.tick, b.episode, b.views, b.frame_id) == (kw["tick"], kw["episode"], tuple(VIEWS), NAME)
        fused = np.zeros(len(VIEWS), bool) if kw["fused"] is None else kw["fused"]
        np.testing.assert_array_equal(b.fused, fused)
        got, s, checked = codec.decode(codec.encode(mean, var, stamp, **kw))   # what the belief node publishes
        assert checked and s == stamp and tree(got) == tree(b)
    assert codec.rejected == {} and codec.slow_encodes == codec.slow_decodes == 0


def test_fast_paths_equal_the_slow_paths_and_a_stock_publisher():
    fast, slow = BeliefCodec(D, VIEWS, NAME), BeliefCodec(D, VIEWS, NAME, fast=False)
    assert not slow.encodes_raw and not slow.decodes_raw
    for mean, var, stamp, kw in _beliefs():
        msg = fast.to_msg(mean, var, stamp, **kw)
        check_wire(fast.encode(mean, var, stamp, **kw), msg, BELIEF, "belief")
        check_wire(slow.encode(mean, var, stamp, **kw), msg, BELIEF, "belief (slow)")
        check_reads(fast, slow, msg, fast_reads_raw=True)
    assert fast.slow_encodes == 0 and slow.slow_encodes == 20
    assert fast.slow_decodes == 0 and slow.slow_decodes == 40


def test_an_open_layout_learns_the_fast_read():
    """The policy node's codec: any layout; the first belief of a size it can use is read the slow way and builds the
    raw read of its layout; a belief of another size is read the slow way and builds nothing."""
    codec = BeliefCodec(fast=True, learn_dims=(D,))
    assert not codec.fixed_layout and codec.decodes_raw and not codec.encodes_raw
    fixed = BeliefCodec(D, VIEWS, NAME)
    sent = [fixed.encode(m, v, s, **kw) for m, v, s, kw in _beliefs(5)]
    reads = [codec.decode(data) for data in sent]
    assert [checked for _, _, checked in reads] == [False, True, True, True, True] and codec.slow_decodes == 1
    for (b, s, _), data in zip(reads, sent):
        assert tree(b) == tree(fixed.decode(data)[0]) and s == b.stamp_ns
    other = BeliefCodec(D - 1, VIEWS, NAME)
    small = other.encode(np.zeros(D - 1), np.ones(D - 1), 5)
    assert [codec.decode(small)[2] for _ in range(2)] == [False, False] and codec.slow_decodes == 3
    assert codec.decode(sent[0])[2]                                      # the learnt layout is kept
    renamed = BeliefCodec(D, VIEWS[::-1], "other").encode(np.zeros(D), np.ones(D), 5)
    assert [codec.decode(renamed)[2] for _ in range(2)] == [False, True]  # a new layout of a usable size: learnt


def test_hostile_messages_are_refused_and_counted():
    codec = BeliefCodec(D, VIEWS, NAME)
    z, one = np.zeros(D, np.float32), np.ones(D)
    # wrong length (never encoded; received: raw and message objects)
    assert reason(codec.encode, z[:-1], one, 5) == "wrong_length"
    assert reason(codec.encode, z, one[:-1], 5) == "wrong_length"
    assert reason(codec.encode, z, one, 5, fused=np.ones(2, bool)) == "wrong_length"
    shorter = BeliefCodec(D - 1, VIEWS, NAME).to_msg(z[:-1], one[:-1], 5)
    assert reason(codec.decode, bytes(serialize_message(shorter))) == "wrong_length"
    uneven = codec.to_msg(z, one, 5)
    uneven.variance = uneven.variance[:-1]
    assert reason(codec.decode, uneven) == "wrong_length"
    # NaN / Inf: never encoded (a mean beyond float32 is inf); received: fast and slow paths alike
    assert reason(codec.encode, np.full(D, np.nan), one, 5) == "non_finite"
    assert reason(codec.encode, np.full(D, 1e39), one, 5) == "non_finite"
    bad = codec.to_msg(z, one, 5)
    bad.variance[3] = float("inf")
    assert reason(codec.decode, bytes(serialize_message(bad))) == "non_finite"               # fast path
    assert reason(BeliefCodec(D, VIEWS, NAME, fast=False).decode, bytes(serialize_message(bad))) == "non_finite"
    # other views, another type, integers out of their field
    assert reason(codec.decode, BeliefCodec(D, VIEWS[::-1], NAME).to_msg(z, one, 5)) == "wrong_names"
    assert reason(codec.decode, ActionCodec().to_msg(np.zeros(4), 5)) == "wrong_type"
    assert reason(codec.encode, z, one, 5, tick=-1) == "wrong_type"
    assert reason(codec.encode, z, one, 5, episode=2**32) == "wrong_type"
    # bad stamps: never encoded; received, refused on both paths
    assert reason(codec.encode, z, one, -1) == "bad_stamp"
    assert reason(codec.encode, z, one, (1 << 31) * 1_000_000_000) == "bad_stamp"
    for sec, nanosec in ((-1, 0), (3, 1_500_000_000)):
        msg = codec.to_msg(z, one, 5)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        assert reason(codec.decode, bytes(serialize_message(msg))) == "bad_stamp"              # fast path
        assert reason(codec.decode, msg) == "bad_stamp"
    assert codec.rejected == {"wrong_length": 5, "non_finite": 3, "wrong_names": 1, "wrong_type": 3, "bad_stamp": 6}

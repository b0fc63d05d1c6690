"""CdrTemplate (f2c_ros/wire/cdr_patch.py), as the codecs build it: its bytes read back as rclpy's serialisation of
codec.to_msg does,
field for field, and they are what a stock publisher sends for that message (canonical CDR: strict readers such as
rosbags accept them; captured from another process, equal to a stock rclpy publisher's bytes off the padding)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from f2c_ros.scenario import DEFAULT_SCENARIO, load_scenario
from f2c_ros.wire import adapters
from f2c_ros.wire.cdr_padding import ignored_bytes
from f2c_ros.wire.codecs import codec_for
from f2c_ros.wire.contract import ActionCodec, BeliefCodec, ObservationCodec
from tests.ros_helpers import random_belief

SCEN = load_scenario(DEFAULT_SCENARIO)
SPECS = {**SCEN.sensors, "contacts_array": replace(SCEN.sensor("contacts"), type=adapters.FLOAT32_MULTI_ARRAY)}
"""Every sensor of the scenario, and the contacts as a (headerless) Float32MultiArray, still supported."""


@pytest.mark.parametrize("view", list(SPECS))
def test_template_bytes_read_back_as_the_message(view):
    spec = SPECS[view]
    tpl = codec_for(spec).template
    assert tpl is not None, f"{view}: no template for {spec.type}"
    rng = np.random.default_rng(1)
    cls = codec_for(spec).message_class
    for _ in range(20):
        x = rng.normal(0, 3, spec.view.size).astype(np.float32)
        stamp = int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 1_000_000_000))
        data = tpl.encode(x, stamp)
        values, got_stamp = codec_for(spec).from_msg(deserialize_message(data, cls))
        np.testing.assert_array_equal(values, x)
        if spec.type != adapters.FLOAT32_MULTI_ARRAY:             # headerless: no stamp
            assert got_stamp == stamp
        ref = deserialize_message(serialize_message(codec_for(spec).to_msg(x, stamp)), cls)
        assert deserialize_message(data, cls) == ref                  # every field
    with pytest.raises(adapters.AdapterError):
        tpl.encode(np.full(spec.view.size, np.nan), 0)
    with pytest.raises(adapters.AdapterError):
        tpl.encode(np.zeros(spec.view.size + 1), 0)


def test_action_template_bytes_deserialise_to_the_same_action():
    """The action codec's template (a patched byte template) equals serialising action_to_msg."""
    tpl = ActionCodec().template
    assert tpl is not None
    cls = adapters.get_message_class(adapters.JOINT_STATE)
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.normal(size=4).astype(np.float32)
        t = int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 1_000_000_000))
        data = tpl.encode(a, t)
        msg = deserialize_message(data, cls)
        got, stamp = adapters.action_from_msg(msg)
        np.testing.assert_array_equal(got, a)
        assert stamp == t and list(msg.name) == list(adapters.ACTION_NAMES)
        ref = bytes(serialize_message(adapters.action_to_msg(a, t)))
        skip = ignored_bytes(msg, ref)               # padding: uninitialised in rclpy's serialisation
        assert [b for i, b in enumerate(data[:tpl.end]) if i not in skip] == \
            [b for i, b in enumerate(ref[:tpl.end]) if i not in skip]
    with pytest.raises(adapters.AdapterError):
        tpl.encode([0.0, np.nan, 0.0, 0.0], 0)


def _random_fused(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.random(n) < rng.uniform(0.1, 0.9)


@pytest.mark.parametrize("frame_id", ["bipedal", ""])
def test_belief_template_equals_the_canonical_belief(frame_id):
    """The belief codec's template (what the belief node sends, f2c_msgs/Belief): for random means, variances, fused
    masks, ticks, episodes and stamps its bytes ARE the canonical serialisation of belief_to_msg's message (what a stock
    publisher sends), and they deserialise to that message: the variance bit for bit in float64 (log gives the
    float32 log-variance back). Its raw decoder (what the policy node reads) returns what the slow path
    (deserialise + belief_from_msg) returns; another layout (names, size, frame id) falls back to it (None)."""
    from f2c_ros.wire.cdr_padding import canonical_bytes

    Belief = adapters.get_message_class(adapters.BELIEF)
    D, views = 24, SCEN.view_names
    codec = BeliefCodec(D, views, frame_id)
    tpl, dec = codec.template, codec.decoder
    assert tpl is not None and dec is not None
    assert [f.name for f in tpl.fields] == ["tick", "episode", "mean", "variance", "fused"]
    assert [str(f.dtype) for f in tpl.fields] == ["<u8", "<u4", "<f4", "<f8", "?"]
    rng = np.random.default_rng(3)
    for k in range(200):
        mean, var, stamp = random_belief(rng, D)
        fused = _random_fused(rng, len(views)) if k else np.zeros(len(views), bool)
        tick, episode = int(rng.integers(0, 2**64, dtype=np.uint64)), int(rng.integers(0, 2**32))
        data = tpl.encode_fields(stamp, tick, episode, mean, var, fused)
        msg = adapters.belief_to_msg(mean, var, stamp, tick=tick, episode=episode, views=views, fused=fused,
                                     frame_id=frame_id)
        assert data == canonical_bytes(msg, bytes(serialize_message(msg)))              # byte for byte
        back = deserialize_message(data, Belief)
        assert back == msg == deserialize_message(serialize_message(msg), Belief)       # every field
        slow = adapters.belief_from_msg(back, D, views)
        assert (slow.stamp_ns, slow.tick, slow.episode, slow.frame_id, slow.views) == (
            stamp, tick, episode, frame_id, tuple(views))
        np.testing.assert_array_equal(slow.fused, fused)
        np.testing.assert_array_equal(slow.mean, mean)
        np.testing.assert_array_equal(slow.variance, var)                                 # float64, exactly
        np.testing.assert_array_equal(np.log(slow.variance).astype(np.float32), np.log(var).astype(np.float32))
        x, got = dec.decode(data)                        # the fast path: the arrays as sent, the stamp
        assert x.dtype == np.float64 and got == stamp
        np.testing.assert_array_equal(x[:D], slow.mean)
        np.testing.assert_array_equal(x[D:], slow.variance)
        fast, got, checked = codec.decode(data)             # the codec's fast read: every field
        assert checked and got == stamp and (fast.tick, fast.episode, fast.frame_id, fast.views) == (
            tick, episode, frame_id, tuple(views))
        assert fast.mean.dtype == np.float32 and fast.variance.dtype == np.float64
        for name in ("mean", "variance", "fused"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name))
    # serialize_message's own bytes (trailing bytes, uninitialised padding) take the fast path too
    x, got = dec.decode(bytes(serialize_message(msg)))
    assert got == msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    np.testing.assert_array_equal(x[D:], np.asarray(msg.variance))
    # another layout: None (the slow path reads it)
    for other in (adapters.belief_to_msg(np.zeros(D, np.float32), np.ones(D), 5, views=views[::-1],
                                         fused=[True] * 5, frame_id=frame_id),
                  adapters.belief_to_msg(np.zeros(D - 1, np.float32), np.ones(D - 1), 5, views=views,
                                         fused=[True] * 5, frame_id=frame_id),
                  adapters.belief_to_msg(np.zeros(D, np.float32), np.ones(D), 5, views=views, fused=[True] * 5,
                                         frame_id=frame_id + "x"),
                  adapters.belief_to_msg(np.zeros(D, np.float32), np.ones(D), 5, frame_id=frame_id)):
        assert dec.decode(bytes(serialize_message(other))) is None
    # NaN/Inf: the fast path rejects it as the slow path does
    bad = adapters.belief_to_msg(np.zeros(D, np.float32), np.ones(D), 5, views=views, fused=[True] * 5,
                                 frame_id=frame_id)
    bad.variance[3] = float("inf")
    with pytest.raises(adapters.AdapterError) as fast:
        dec.decode(bytes(serialize_message(bad)))
    with pytest.raises(adapters.AdapterError) as slow_err:
        adapters.belief_from_msg(bad, D, views)
    assert fast.value.reason == slow_err.value.reason == "non_finite"


def test_belief_template_validates_like_belief_to_msg():
    """Nothing malformed is ever encoded: the same reasons as belief_to_msg."""
    D, views = 4, SCEN.view_names
    tpl = BeliefCodec(D, views, SCEN.name).template
    ok = (0, 0, np.zeros(D, np.float32), np.ones(D), np.ones(5, bool))

    def reason(i, value):
        args = list(ok)
        args[i] = value
        with pytest.raises(adapters.AdapterError) as err:
            tpl.encode_fields(7, *args)
        return err.value.reason

    assert reason(2, [0.0, np.nan, 0.0, 0.0]) == "non_finite"
    assert reason(2, [0.0, 1e39, 0.0, 0.0]) == "non_finite"       # inf in float32
    assert reason(3, [1.0, 1.0, np.inf, 1.0]) == "non_finite"
    assert reason(2, np.zeros(D + 1)) == "wrong_length"
    assert reason(3, np.ones(D - 1)) == "wrong_length"
    assert reason(4, np.ones(4, bool)) == "wrong_length"
    assert reason(0, -1) == "wrong_type" and reason(0, 2**64) == "wrong_type" and reason(1, 2**32) == "wrong_type"
    with pytest.raises(TypeError):
        tpl.encode_fields(7, *ok[:4])
    with pytest.raises(TypeError, match="encode_fields"):
        tpl.encode(np.zeros(2 * D), 7)
    assert tpl.encode_fields(7, *ok) == BeliefCodec(D, views, SCEN.name).template.encode_fields(7, *ok)
    assert BeliefCodec(0, views, "").template is None
    # without views the fused field is empty
    empty = BeliefCodec(D, (), "").template
    data = empty.encode_fields(7, 1, 2, np.zeros(D, np.float32), np.ones(D), [])
    assert deserialize_message(data, adapters.get_message_class(adapters.BELIEF)) == adapters.belief_to_msg(
        np.zeros(D, np.float32), np.ones(D), 7, tick=1, episode=2)


def test_the_old_template_constructors_are_the_codecs_templates():
    """f2c_ros.wire.cdr_template.CdrTemplate.for_action / for_belief / for_observation (kept for the belief node) give
    the codecs' templates: the same bytes for the same values."""
    from f2c_ros.wire.cdr_template import CdrTemplate

    rng = np.random.default_rng(7)
    a, mean, var = rng.normal(size=4).astype(np.float32), rng.normal(size=24).astype(np.float32), np.ones(24)
    fused = np.ones(len(SCEN.view_names), bool)
    assert CdrTemplate.for_action().encode(a, 9) == ActionCodec().template.encode(a, 9) == ActionCodec().encode(a, 9)
    old, new = CdrTemplate.for_belief(24, SCEN.view_names, SCEN.name), BeliefCodec(24, SCEN.view_names, SCEN.name)
    assert old.encode_fields(9, 3, 1, mean, var, fused) == new.encode(mean, var, 9, tick=3, episode=1, fused=fused)
    assert CdrTemplate.for_observation(24).encode(mean, 9) == ObservationCodec(24).encode(mean, 9)
    assert CdrTemplate.for_belief(0) is None


# ---------------------------------------------------------------------------------------------- on the wire
def _cases():
    """(kind, template, encode(x, stamp) -> bytes, message builder, message type) of every template the service
    publishes from."""
    from tests.wire_publisher import belief_fields, belief_message

    def plain(tpl):
        return tpl.encode

    out = [(v, codec_for(s).template, plain, codec_for(s).to_msg, s.type)
           for v, s in SPECS.items()]
    out.append(("action", ActionCodec().template, plain, adapters.action_to_msg, adapters.JOINT_STATE))
    out.append(("belief", BeliefCodec(24, SCEN.view_names, SCEN.name).template,
                lambda tpl: lambda x, t: tpl.encode_fields(t, *belief_fields(x, t)), belief_message, adapters.BELIEF))
    out.append(("observation", ObservationCodec(24).template, plain, adapters.observation_to_msg,
                adapters.JOINT_STATE))
    return out


def test_template_bytes_are_canonical_cdr_that_strict_readers_accept(tmp_path):
    """The template's bytes are the canonical CDR of the message (encapsulation header + fields + CDR's own
    alignment padding, zeros; nothing past the last field: what a stock publisher sends); rclpy's serialisation
    has the same bytes off the padding but trailing ones after them (8 for a JointState with names), which
    rosbags' strict deserialize_cdr rejects. Written to a bag, each message reads strictly with rosbags and with
    the mcap ROS 2 decoder, to the values encoded."""
    from rclpy.serialization import serialize_message

    from f2c_ros.bags.bag_writer import BagWriter
    from tests.wire_helpers import TS_F2C, assert_stock_bytes, msg_tree, read_bag_strictly
    from tests.wire_publisher import wire_values

    sent = {}
    with BagWriter(tmp_path / "bag") as bag:
        for kind, tpl, encoder, build, msgtype in _cases():
            assert tpl is not None, kind
            encode = encoder(tpl)
            bag.add_topic(f"/{kind}", msgtype, [])
            for k in range(5):
                x, stamp = wire_values(kind if kind not in ("observation", "contacts_array") else
                                       {"observation": "belief", "contacts_array": "contacts"}[kind], k)
                x = x if kind == "belief" else x[:tpl.size]
                data = encode(x, stamp)
                msg = build(x, stamp)
                ref = bytes(serialize_message(msg))
                assert_stock_bytes(data, ref, msg, kind)
                meant = deserialize_message(ref, type(msg))                               # float32 fields as sent
                assert msg_tree(TS_F2C.deserialize_cdr(data, msgtype)) == msg_tree(meant)  # strict: no size mismatch
                bag.write(f"/{kind}", 1_000 + k, data)
                sent.setdefault(kind, []).append(meant)
            if len(ref) > len(data) + 3:      # rclpy's own bytes: what the old templates were (strictly unreadable)
                with pytest.raises(Exception, match="size mismatch"):
                    TS_F2C.deserialize_cdr(ref, msgtype)
    got = read_bag_strictly(tmp_path / "bag")
    assert {k: len(v) for k, v in got.items()} == {f"/{k}": 5 for k in sent}
    for kind, msgs in sent.items():
        assert [msg_tree(m.rosbags) for m in got[f"/{kind}"]] == [msg_tree(m) for m in msgs]


def test_service_bytes_on_the_wire_equal_a_stock_publishers():
    """From another process (tests/wire_publisher.py: the sensor node's own send for every view, the belief and
    action templates as the belief and policy nodes publish them), captured with raw subscriptions: what the
    service sends equals what a stock rclpy publisher sends for the same message object, byte for byte off the
    alignment padding (located by cdr_padding), with the same length and zero padding, and it deserialises to
    the message meant."""
    import rclpy

    from tests.ros_helpers import MessageCollector, in_private_netns, node_output, start_context, start_node, stop_node
    from tests.wire_helpers import assert_stock_bytes
    from tests.wire_publisher import kinds, stock_message, wire_values

    if not in_private_netns():
        pytest.skip("ROS graph tests run only inside scripts/netns.sh (private network namespace)")
    n = 5
    ctx = start_context()
    try:
        names = kinds()
        classes = {k: codec_for(SCEN.sensors[k]).message_class if k in SCEN.sensors
                   else adapters.get_message_class(adapters.BELIEF if k == "belief" else adapters.JOINT_STATE)
                   for k in names}
        topics = {f"/wire/{k}/{side}": classes[k] for k in names for side in ("service", "stock")}
        with MessageCollector(ctx, topics, raw=True) as col:
            proc = start_node("tests.wire_publisher", str(n))
            try:
                arrived = col.wait_for({t: n for t in topics}, timeout=90)
            finally:
                rc, out = stop_node(proc, timeout=30) if proc.poll() is None else (proc.wait(), node_output(proc))
            assert arrived, (col.counts(), out[-3000:])
            got = {t: list(v) for t, v in col.messages.items()}
        assert rc in (0, -2), out[-3000:]
    finally:
        rclpy.shutdown(context=ctx)
    for kind in names:
        service, stock = got[f"/wire/{kind}/service"], got[f"/wire/{kind}/stock"]
        assert len(service) == len(stock) == n, kind
        for k, (ours, theirs) in enumerate(zip(service, stock)):
            ours, theirs = bytes(ours), bytes(theirs)
            x, stamp = wire_values(kind, k)
            msg = stock_message(kind, x, stamp)
            assert len(ours) == len(theirs), f"{kind}: the service sends {len(ours)} bytes, a stock publisher " \
                                             f"{len(theirs)}"
            assert_stock_bytes(ours, theirs, msg, f"{kind} #{k}")                  # zeros in the padding
            assert_stock_bytes(theirs, ours, msg, f"{kind} #{k} (stock)", zero_padding=False)
            meant = deserialize_message(serialize_message(msg), classes[kind])          # float32 fields as sent
            assert deserialize_message(ours, classes[kind]) == meant == deserialize_message(theirs, classes[kind])

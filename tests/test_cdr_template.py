"""CdrTemplate (f2c_ros/cdr_template.py): its bytes read back as rclpy's serialisation of adapters.to_msg does,
field for field, and they are what a stock publisher sends for that message (canonical CDR: strict readers such as
rosbags accept them; captured from another process, equal to a stock rclpy publisher's bytes off the padding)."""
from __future__ import annotations

import functools

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from f2c_ros import adapters
from f2c_ros.cdr_padding import ignored_bytes
from f2c_ros.cdr_template import CdrTemplate
from f2c_ros.scenario import DEFAULT_SCENARIO, load_scenario
from tests.ros_helpers import random_belief

SCEN = load_scenario(DEFAULT_SCENARIO)


@pytest.mark.parametrize("view", list(SCEN.sensors))
def test_template_bytes_read_back_as_the_message(view):
    spec = SCEN.sensors[view]
    tpl = CdrTemplate.for_spec(spec)
    assert tpl is not None, f"{view}: no template for {spec.type}"
    rng = np.random.default_rng(1)
    cls = adapters.message_class(spec)
    for _ in range(20):
        x = rng.normal(0, 3, spec.view.size).astype(np.float32)
        stamp = int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 1_000_000_000))
        data = tpl.encode(x, stamp)
        values, got_stamp = adapters.from_msg(spec, deserialize_message(data, cls))
        np.testing.assert_array_equal(values, x)
        if spec.type != adapters.FLOAT32_MULTI_ARRAY:             # headerless: no stamp
            assert got_stamp == stamp
        ref = deserialize_message(serialize_message(adapters.to_msg(spec, x, stamp)), cls)
        assert deserialize_message(data, cls) == ref                  # every field
    with pytest.raises(adapters.AdapterError):
        tpl.encode(np.full(spec.view.size, np.nan), 0)
    with pytest.raises(adapters.AdapterError):
        tpl.encode(np.zeros(spec.view.size + 1), 0)


def test_action_template_bytes_deserialise_to_the_same_action():
    """CdrTemplate.for_action (a patched byte template) equals serialising action_to_msg."""
    tpl = CdrTemplate.for_action()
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


def test_belief_template_and_decoder_keep_the_variance_float64():
    """CdrTemplate.for_belief (what the belief node sends) and RawViewDecoder.for_belief (what the policy node
    reads): two value runs (position = mean, effort = variance); the bytes deserialise to belief_to_msg's
    message, the variance bit for bit in float64 (log gives the float32 log-variance back), and the decoder
    returns the arrays as sent; names other than s0.. fall back to deserialising."""
    from sensor_msgs.msg import JointState

    from f2c_ros.raw_views import RawViewDecoder

    D = 24
    tpl, dec = CdrTemplate.for_belief(D), RawViewDecoder.for_belief(D)
    assert tpl is not None and len(tpl._runs) == 2 and dec is not None and len(dec._runs) == 2
    rng = np.random.default_rng(3)
    for _ in range(20):
        mean, var, stamp = random_belief(rng, D)
        logvar = np.log(var).astype(np.float32)
        data = tpl.encode(np.concatenate([mean, var]), stamp)
        msg = deserialize_message(data, JointState)
        assert msg == deserialize_message(serialize_message(adapters.belief_to_msg(mean, var, stamp)), JointState)
        x, got = dec.decode(data)                        # what the policy node reads: the arrays as sent
        assert x.dtype == np.float64 and got == stamp
        np.testing.assert_array_equal(x[:D], np.asarray(msg.position))
        np.testing.assert_array_equal(x[D:], var)
        np.testing.assert_array_equal(np.log(np.asarray(msg.effort)).astype(np.float32), logvar)
        m, _, got_stamp = adapters.belief_from_msg(msg, D)
        np.testing.assert_array_equal(m, mean)
        assert got_stamp == stamp
    other = adapters.belief_to_msg(np.zeros(D, np.float32), np.ones(D), 5)
    other.name = [f"z{i}" for i in range(D)]
    assert dec.decode(bytes(serialize_message(other))) is None
    assert dec.decode(bytes(serialize_message(adapters.belief_to_msg(np.zeros(D - 1, np.float32), np.ones(D - 1),
                                                                     5)))) is None
    bad = np.zeros(2 * D)
    bad[D + 1] = np.inf
    with pytest.raises(adapters.AdapterError, match="non_finite|NaN"):
        tpl.encode(bad, 0)
    with pytest.raises(adapters.AdapterError):
        tpl.encode(np.zeros(2 * D - 1), 0)


# ---------------------------------------------------------------------------------------------- on the wire
def _cases():
    """(kind, template, message builder, message type) of every template the service publishes from."""
    out = [(v, CdrTemplate.for_spec(s), functools.partial(adapters.to_msg, s), s.type) for v, s in SCEN.sensors.items()]
    out.append(("action", CdrTemplate.for_action(), adapters.action_to_msg, adapters.JOINT_STATE))
    out.append(("belief", CdrTemplate.for_belief(24),
                lambda x, t: adapters.belief_to_msg(x[:24].astype(np.float32), x[24:], t), adapters.JOINT_STATE))
    out.append(("observation", CdrTemplate.for_observation(24), adapters.observation_to_msg, adapters.JOINT_STATE))
    return out


def test_template_bytes_are_canonical_cdr_that_strict_readers_accept(tmp_path):
    """The template's bytes are the canonical CDR of the message (encapsulation header + fields + CDR's own
    alignment padding, zeros; nothing past the last field: what a stock publisher sends); rclpy's serialisation
    has the same bytes off the padding but trailing ones after them (8 for a JointState with names), which
    rosbags' strict deserialize_cdr rejects. Written to a bag, each message reads strictly with rosbags and with
    the mcap ROS 2 decoder, to the values encoded."""
    from rclpy.serialization import serialize_message

    from f2c_ros.bag_writer import BagWriter
    from tests.wire_helpers import TS, assert_stock_bytes, msg_tree, read_bag_strictly
    from tests.wire_publisher import wire_values

    sent = {}
    with BagWriter(tmp_path / "bag") as bag:
        for kind, tpl, build, msgtype in _cases():
            assert tpl is not None, kind
            bag.add_topic(f"/{kind}", msgtype, [])
            for k in range(5):
                x, stamp = wire_values(kind if kind != "observation" else "belief", k)
                x = x[:tpl.size]
                data = tpl.encode(x, stamp)
                msg = build(x, stamp)
                ref = bytes(serialize_message(msg))
                assert_stock_bytes(data, ref, msg, kind)
                meant = deserialize_message(ref, type(msg))                               # float32 fields as sent
                assert msg_tree(TS.deserialize_cdr(data, msgtype)) == msg_tree(meant)    # strict: no size mismatch
                bag.write(f"/{kind}", 1_000 + k, data)
                sent.setdefault(kind, []).append(meant)
            if len(ref) > len(data) + 3:      # rclpy's own bytes: what the old templates were (strictly unreadable)
                with pytest.raises(Exception, match="size mismatch"):
                    TS.deserialize_cdr(ref, msgtype)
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
        classes = {k: adapters.message_class(SCEN.sensors[k]) if k in SCEN.sensors
                   else adapters.get_message_class(adapters.JOINT_STATE) for k in names}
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

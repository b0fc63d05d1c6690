"""CdrTemplate (f2c_ros/cdr_template.py): its bytes read back as
rclpy's serialisation of adapters.to_msg does, field for field."""
from __future__ import annotations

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

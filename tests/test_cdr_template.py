"""CdrTemplate (f2c_ros/cdr_template.py): its bytes read back as
rclpy's serialisation of adapters.to_msg does, field for field."""
from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from f2c_ros import adapters
from f2c_ros.cdr_template import CdrTemplate
from f2c_ros.scenario import DEFAULT_SCENARIO, load_scenario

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
        assert data[:tpl.end] == bytes(serialize_message(adapters.action_to_msg(a, t)))[:tpl.end]
    with pytest.raises(adapters.AdapterError):
        tpl.encode([0.0, np.nan, 0.0, 0.0], 0)

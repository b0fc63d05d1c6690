"""Raw CDR fast path of the belief node (f2c_ros.raw_views): equal to deserialise + from_msg, or None."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from f2c_core.views import ViewSpec
from f2c_ros import adapters as A
from f2c_ros.raw_views import RawViewDecoder
from f2c_ros.scenario import SensorSpec, load_scenario

SCEN = load_scenario()


def _bytes(msg) -> bytes:
    return bytes(serialize_message(msg))


def _slow(spec: SensorSpec, data: bytes):
    return A.from_msg(spec, deserialize_message(data, A.message_class(spec)))


@pytest.mark.parametrize("view", SCEN.view_names)
def test_decode_equals_deserialise_then_from_msg(view):
    spec = SCEN.sensor(view)
    dec = RawViewDecoder.for_spec(spec)
    assert dec is not None, view
    rng = np.random.default_rng(0)
    for _ in range(100):
        values = rng.normal(0, 3, spec.view.size).astype(np.float32)
        if spec.view.kind == "binary":
            values = (values > 0).astype(np.float32)
        stamp = int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 1_000_000_000))
        data = _bytes(A.to_msg(spec, values, stamp))
        got, want = dec.decode(data), _slow(spec, data)
        assert got is not None
        np.testing.assert_array_equal(got[0], want[0])
        assert got[0].dtype == np.float32 and got[1] == want[1]
        np.testing.assert_array_equal(got[0], values)
        assert got[1] == (None if spec.type == A.FLOAT32_MULTI_ARRAY else stamp)


@pytest.mark.parametrize("view", SCEN.view_names)
def test_non_finite_values_are_rejected_like_from_msg(view):
    spec = SCEN.sensor(view)
    msg = A.to_msg(spec, np.zeros(spec.view.size, np.float32), 5)
    field = A._field(spec)
    if spec.type == A.JOINT_STATE:
        setattr(msg, field, [float("nan")] + [0.0] * (spec.view.size - 1))
    elif spec.type == A.TWIST_STAMPED:
        msg.twist.linear.x = float("inf")
    elif spec.type == A.FLOAT32_MULTI_ARRAY:
        msg.data = [float("nan")] * spec.view.size
    else:
        msg.ranges = [float("inf")] + [0.5] * (spec.view.size - 1)
    data = _bytes(msg)
    with pytest.raises(A.AdapterError) as fast:
        RawViewDecoder.for_spec(spec).decode(data)
    with pytest.raises(A.AdapterError) as slow:
        _slow(spec, data)
    assert fast.value.reason == slow.value.reason == "non_finite"


def test_other_layouts_fall_back_to_the_slow_path():
    angles = SCEN.sensor("angles")
    dec = RawViewDecoder.for_spec(angles)
    values = np.arange(5, dtype=np.float32)
    canonical = A.to_msg(angles, values, 7)
    # names in another order: not canonical; the slow path reorders them
    swapped = A.to_msg(angles, values[::-1].copy(), 7)
    swapped.name = list(angles.names)[::-1]
    assert dec.decode(_bytes(swapped)) is None
    np.testing.assert_array_equal(_slow(angles, _bytes(swapped))[0], values)
    # another frame id, extra velocity values, truncated or garbage bytes
    other_frame = A.to_msg(angles, values, 7)
    other_frame.header.frame_id = "base_link"
    extra = A.to_msg(angles, values, 7)
    extra.velocity = [0.0] * 5
    full = _bytes(canonical)
    for data in (_bytes(other_frame), _bytes(extra), full[:-1], full + b"\0", bytes(len(full))):
        assert dec.decode(data) is None
    # a MultiArray labelled for another view: the slow path rejects it with its reason
    contacts = SCEN.sensor("contacts")
    msg = A.to_msg(contacts, np.ones(2, np.float32), 0)
    msg.layout.dim[0].label = "lidar"
    assert RawViewDecoder.for_spec(contacts).decode(_bytes(msg)) is None
    with pytest.raises(A.AdapterError, match="label"):
        _slow(contacts, _bytes(msg))


def test_twist_with_a_non_contiguous_field_and_images():
    hull = SCEN.sensor("hull_velocity")
    spec = replace(hull, field="linear.x,angular.z")
    dec = RawViewDecoder.for_spec(spec)
    data = _bytes(A.to_msg(spec, np.array([1.5, -2.0], np.float32), 3))
    assert dec is None or np.array_equal(dec.decode(data)[0], _slow(spec, data)[0])
    image = SensorSpec(view=ViewSpec(name="cam0", kind="image", shape=(3, 8, 8)), topic="/cam0", type=A.IMAGE,
                       field="rgb8")
    assert RawViewDecoder.for_spec(image) is None

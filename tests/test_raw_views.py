"""Raw CDR fast path of the belief node (f2c_ros.wire.raw_views): equal to deserialise + from_msg, or None."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from f2c_core.views import ViewSpec
from f2c_ros.scenario import SensorSpec, load_scenario
from f2c_ros.wire import adapters as A
from f2c_ros.wire.codecs import codec_for
from f2c_ros.wire.contract import ObservationCodec

SCEN = load_scenario()
SPECS = {**SCEN.sensors, "contacts_array": replace(SCEN.sensor("contacts"), type=A.FLOAT32_MULTI_ARRAY)}
"""Every sensor of the scenario, and the contacts as a (headerless) Float32MultiArray, still supported."""


def _bytes(msg) -> bytes:
    return bytes(serialize_message(msg))


def _slow(spec: SensorSpec, data: bytes):
    return codec_for(spec).from_msg(deserialize_message(data, codec_for(spec).message_class))


@pytest.mark.parametrize("view", list(SPECS))
def test_decode_equals_deserialise_then_from_msg(view):
    spec = SPECS[view]
    dec = codec_for(spec).decoder
    assert dec is not None, view
    rng = np.random.default_rng(0)
    for _ in range(100):
        values = rng.normal(0, 3, spec.view.size).astype(np.float32)
        if spec.view.kind == "binary":
            values = (values > 0).astype(np.float32)
        stamp = int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 1_000_000_000))
        data = _bytes(codec_for(spec).to_msg(values, stamp))
        got, want = dec.decode(data), _slow(spec, data)
        assert got is not None
        np.testing.assert_array_equal(got[0], want[0])
        assert got[0].dtype == np.float32 and got[1] == want[1]
        np.testing.assert_array_equal(got[0], values)
        assert got[1] == (None if spec.type == A.FLOAT32_MULTI_ARRAY else stamp)   # the contacts: stamped


@pytest.mark.parametrize("view", list(SPECS))
def test_non_finite_values_are_rejected_like_from_msg(view):
    spec = SPECS[view]
    msg = codec_for(spec).to_msg(np.zeros(spec.view.size, np.float32), 5)
    field = codec_for(spec).field
    if spec.type == A.JOINT_STATE:
        setattr(msg, field, [float("nan")] + [0.0] * (spec.view.size - 1))
    elif spec.type == A.TWIST_STAMPED:
        msg.twist.linear.x = float("inf")
    elif spec.type in (A.FLOAT32_MULTI_ARRAY, A.VIEW_STATE):
        msg.data = [float("nan")] * spec.view.size
    else:
        msg.ranges = [float("inf")] + [0.5] * (spec.view.size - 1)
    data = _bytes(msg)
    with pytest.raises(A.AdapterError) as fast:
        codec_for(spec).decoder.decode(data)
    with pytest.raises(A.AdapterError) as slow:
        _slow(spec, data)
    assert fast.value.reason == slow.value.reason == "non_finite"


def test_other_layouts_fall_back_to_the_slow_path():
    angles = SCEN.sensor("angles")
    dec = codec_for(angles).decoder
    values = np.arange(5, dtype=np.float32)
    canonical = codec_for(angles).to_msg(values, 7)
    # names in another order: not canonical; the slow path reorders them
    swapped = codec_for(angles).to_msg(values[::-1].copy(), 7)
    swapped.name = list(angles.names)[::-1]
    assert dec.decode(_bytes(swapped)) is None
    np.testing.assert_array_equal(_slow(angles, _bytes(swapped))[0], values)
    # another frame id, extra velocity values, truncated or garbage bytes
    other_frame = codec_for(angles).to_msg(values, 7)
    other_frame.header.frame_id = "base_link"
    extra = codec_for(angles).to_msg(values, 7)
    extra.velocity = [0.0] * 5
    full = _bytes(canonical)
    for data in (_bytes(other_frame), _bytes(extra), full[:dec.content_end - 1], bytes(len(full))):
        assert dec.decode(data) is None
    # trailing bytes are not read (serialize_message appends some, a DDS writer none): same values either way
    for data in (full[:dec.content_end], full + b"\0"):
        cls = codec_for(angles).message_class
        assert deserialize_message(data, cls) == deserialize_message(full, cls)
        np.testing.assert_array_equal(dec.decode(data)[0], values)
    # a MultiArray labelled for another view: the slow path rejects it with its reason
    array = SPECS["contacts_array"]
    msg = codec_for(array).to_msg(np.ones(2, np.float32), 0)
    msg.layout.dim[0].label = "lidar"
    assert codec_for(array).decoder.decode(_bytes(msg)) is None
    with pytest.raises(A.AdapterError, match="label"):
        _slow(array, _bytes(msg))
    # a ViewState: its names in another order (the slow path reorders), another view's frame id (rejected),
    # more values (rejected): never the fast path
    contacts = SCEN.sensor("contacts")
    dec = codec_for(contacts).decoder
    swapped = codec_for(contacts).to_msg(np.array([0.0, 1.0], np.float32), 3)
    swapped.names = ["leg2", "leg1"]
    assert dec.decode(_bytes(swapped)) is None
    np.testing.assert_array_equal(_slow(contacts, _bytes(swapped))[0], [1.0, 0.0])
    other = codec_for(contacts).to_msg(np.ones(2, np.float32), 3)
    other.header.frame_id = "lidar"
    longer = codec_for(contacts).to_msg(np.ones(2, np.float32), 3)
    longer.data = [1.0, 1.0, 1.0]
    for bad, reason in ((other, "wrong_label"), (longer, "wrong_length")):
        assert dec.decode(_bytes(bad)) is None
        with pytest.raises(A.AdapterError) as err:
            _slow(contacts, _bytes(bad))
        assert err.value.reason == reason


def test_twist_with_a_non_contiguous_field_and_images():
    hull = SCEN.sensor("hull_velocity")
    spec = replace(hull, field="linear.x,angular.z")
    dec = codec_for(spec).decoder
    data = _bytes(codec_for(spec).to_msg(np.array([1.5, -2.0], np.float32), 3))
    assert dec is None or np.array_equal(dec.decode(data)[0], _slow(spec, data)[0])
    image = SensorSpec(view=ViewSpec(name="cam0", kind="image", shape=(3, 8, 8)), topic="/cam0", type=A.IMAGE,
                       field="rgb8")
    assert codec_for(image).decoder is None


def test_observation_decoder_equals_observation_from_msg():
    """The sensors' fast read of the simulator observation (raw_observation): same values, stamp and errors as
    deserialise + observation_from_msg; another layout (names, other size) falls back (None)."""
    from sensor_msgs.msg import JointState

    dec = ObservationCodec(24).decoder
    assert dec is not None
    rng = np.random.default_rng(1)
    for _ in range(100):
        obs = rng.normal(0, 5, 24).astype(np.float32)
        stamp = int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 1_000_000_000))
        data = _bytes(A.observation_to_msg(obs, stamp))
        got = dec.decode(data)
        want = A.observation_from_msg(deserialize_message(data, JointState))
        np.testing.assert_array_equal(got[0], want[0])
        assert got[0].dtype == np.float32 and got[1] == want[1] == stamp
    bad = A.observation_to_msg(np.zeros(24, np.float32), 5)
    bad.position[3] = float("nan")
    with pytest.raises(A.AdapterError) as fast:
        dec.decode(_bytes(bad))
    with pytest.raises(A.AdapterError) as slow:
        A.observation_from_msg(deserialize_message(_bytes(bad), JointState))
    assert fast.value.reason == slow.value.reason == "non_finite"
    named = A.observation_to_msg(np.zeros(24, np.float32), 5)
    named.name = [f"j{i}" for i in range(24)]
    assert dec.decode(_bytes(named)) is None
    assert dec.decode(_bytes(A.observation_to_msg(np.zeros(23, np.float32), 5))) is None


def _messages():
    rng = np.random.default_rng(4)
    out = []
    for view in SCEN.view_names:
        spec = SCEN.sensor(view)
        values = rng.normal(0, 2, spec.view.size).astype(np.float32)
        if spec.view.kind == "binary":
            values = (values > 0).astype(np.float32)
        out.append((codec_for(spec).decoder, codec_for(spec).to_msg(values, 77_000_000_123), values))
    obs = rng.normal(0, 2, 24).astype(np.float32)
    out.append((ObservationCodec(24).decoder, A.observation_to_msg(obs, 77_000_000_123), obs))
    return out


def test_padding_bytes_are_ignored_like_rclpy_ignores_them():
    """rclpy leaves CDR padding and trailing bytes uninitialised (they differ between processes): the decoder
    must not compare them. Random garbage there: rclpy reads the same message, the decoder the same values."""
    from f2c_ros.wire.cdr_padding import ignored_bytes

    rng = np.random.default_rng(5)
    obs_pad = ignored_bytes(A.observation_to_msg(np.zeros(24, np.float32), 0),
                            _bytes(A.observation_to_msg(np.zeros(24, np.float32), 0)))
    assert {17, 18, 19} <= obs_pad              # after the header's empty frame id (4 + 8 + 4 + 1 bytes)
    for dec, msg, values in _messages():
        data = _bytes(msg)
        pad = sorted(ignored_bytes(msg, data))
        assert pad, dec
        for _ in range(10):
            buf = bytearray(data)
            for i in pad:
                buf[i] = int(rng.integers(0, 256))
            garbled = bytes(buf)
            assert deserialize_message(garbled, type(msg)) == deserialize_message(data, type(msg))
            got = dec.decode(garbled)
            assert got is not None, dec
            np.testing.assert_array_equal(got[0], values)
            assert got[1] in (None, 77_000_000_123)


def test_messages_serialised_in_another_process_take_the_fast_path(tmp_path):
    """What broke before: a sensor process's bytes never matched the belief node's template (different padding
    garbage), so every message took the slow path."""
    import pickle
    import subprocess
    import sys

    script = (
        "import pickle, sys, numpy as np\n"
        "from rclpy.serialization import serialize_message\n"
        "from f2c_ros.wire import adapters as A\n"
        "from f2c_ros.wire.codecs import codec_for\n"
        "from f2c_ros.scenario import load_scenario\n"
        "s = load_scenario()\n"
        "out = {n: codec_for(sp).encode(np.arange(sp.view.size, dtype=np.float32), 5_000_000_007)\n"
        "       for n, sp in s.sensors.items()}\n"
        "out['observation'] = bytes(serialize_message(A.observation_to_msg(np.arange(24, dtype=np.float32), 9)))\n"
        "pickle.dump(out, open(sys.argv[1], 'wb'))\n")
    path = tmp_path / "bytes.pkl"
    subprocess.run([sys.executable, "-c", script, str(path)], check=True, timeout=120)
    sent = pickle.loads(path.read_bytes())
    for view in SCEN.view_names:
        spec = SCEN.sensor(view)
        got = codec_for(spec).decoder.decode(sent[view])
        assert got is not None, view
        np.testing.assert_array_equal(got[0], np.arange(spec.view.size, dtype=np.float32))
    got = ObservationCodec(24).decoder.decode(sent["observation"])
    assert got is not None and got[1] == 9
    np.testing.assert_array_equal(got[0], np.arange(24, dtype=np.float32))


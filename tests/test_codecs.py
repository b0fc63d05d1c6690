"""The view codecs (f2c_ros/wire/codecs/, one module per message type), parametrised over the registry: every codec
round-trips, rejects hostile messages with an AdapterError reason (and counts them), and its fast paths (template
encoding, raw decoding) give exactly what the slow ones (build + canonical serialisation, deserialise + from_msg)
give. A new codec module is picked up by the parametrisation; it needs one example spec in EXAMPLES below."""
from __future__ import annotations

import pkgutil
from dataclasses import replace

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from f2c_core.views import ViewSpec
from f2c_ros.scenario import SensorSpec
from f2c_ros.wire import adapters as A
from f2c_ros.wire import codecs
from f2c_ros.wire.cdr_padding import canonical_bytes
from f2c_ros.wire.codec import REGISTRY, ViewCodec
from f2c_ros.wire.codecs import SUPPORTED_TYPES, check_spec, codec_for, default_field

EXAMPLES = {
    A.JOINT_STATE: SensorSpec(ViewSpec("joints", "real", 3), "/joints", A.JOINT_STATE, "velocity", ("a", "b", "c")),
    A.TWIST_STAMPED: SensorSpec(ViewSpec("twist", "real", 3), "/twist", A.TWIST_STAMPED, "linear.xy,angular.z"),
    A.FLOAT32_MULTI_ARRAY: SensorSpec(ViewSpec("array", "real", 4), "/array", A.FLOAT32_MULTI_ARRAY),
    A.LASER_SCAN: SensorSpec(ViewSpec("lidar", "real", 10), "/lidar", A.LASER_SCAN),
    A.IMAGE: SensorSpec(ViewSpec("cam0", "image", shape=(3, 4, 5)), "/cam0", A.IMAGE),
    A.VIEW_STATE: SensorSpec(ViewSpec("contacts", "binary", 2), "/contacts", A.VIEW_STATE, "", ("left", "right")),
}
"""One sensor spec per message type (a spec without field takes the type's default)."""

TYPES = sorted(REGISTRY)
STAMP = 1_234_567_890_123


def _spec(msgtype: str) -> SensorSpec:
    spec = EXAMPLES[msgtype]
    return spec if spec.field else replace(spec, field=default_field(msgtype, spec.view))


def _values(codec: ViewCodec, seed: int = 0):
    rng = np.random.default_rng(seed)
    if codec.view.kind == "image":
        return rng.integers(0, 256, size=codec.view.shape, dtype=np.uint8)
    x = rng.normal(0, 3, codec.view.size).astype(np.float32)
    return (x > 0).astype(np.float32) if codec.view.kind == "binary" else x


def _reason(fn, *args) -> str:
    with pytest.raises(A.AdapterError) as info:
        fn(*args)
    assert str(info.value)
    return info.value.reason


def _other_size(spec: SensorSpec) -> SensorSpec:
    """The same sensor with one value more (one row more for an image)."""
    v = spec.view
    if v.kind == "image":
        return replace(spec, view=replace(v, shape=(v.shape[0], v.shape[1] + 1, v.shape[2])))
    field = "linear.xyz,angular.z" if spec.type == A.TWIST_STAMPED else spec.field
    names = (*spec.names, "extra") if spec.names else ()
    return replace(spec, view=replace(v, size=v.size + 1), field=field, names=names)


# ---------------------------------------------------------------------------------------------- the registry
def test_every_codec_module_registers_one_type_and_has_an_example():
    modules = {m.name for m in pkgutil.iter_modules(codecs.__path__)}
    by_module = {cls.__module__.rsplit(".", 1)[-1] for cls in REGISTRY.values()}
    assert by_module == modules and len(REGISTRY) == len(modules)
    assert set(SUPPORTED_TYPES) == set(REGISTRY) == set(EXAMPLES), "add an example spec for each new codec"
    assert {"joint_state", "twist_stamped", "float32_multi_array", "laser_scan", "image", "view_state"} <= modules


def test_unsupported_types_are_rejected():
    spec = replace(_spec(A.LASER_SCAN), type="sensor_msgs/msg/Range")
    assert _reason(check_spec, spec) == "wrong_type"
    assert _reason(codec_for, spec) == "wrong_type"
    assert default_field("sensor_msgs/msg/Range", spec.view) == ""


@pytest.mark.parametrize("msgtype", TYPES)
def test_spec_check_and_default_field(msgtype):
    spec = _spec(msgtype)
    check_spec(spec)
    codec = codec_for(spec)
    assert type(codec) is REGISTRY[msgtype] and codec.type == msgtype
    assert codec.field == spec.field and isinstance(codec.to_msg(_values(codec), 0), codec.message_class)
    # an image type cannot carry a vector view, nor a vector type an image
    other = (ViewSpec("v", "real", 3) if spec.view.kind == "image" else ViewSpec("v", "image", shape=(1, 2, 2)))
    assert _reason(check_spec, replace(spec, view=other, field="", names=())) == "wrong_type"
    assert _reason(check_spec, replace(spec, field="no_such_field")) == "wrong_type"


# ---------------------------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("msgtype", TYPES)
def test_round_trip(msgtype):
    codec = codec_for(_spec(msgtype))
    x = _values(codec)
    values, stamp = codec.from_msg(codec.to_msg(x, STAMP))
    np.testing.assert_array_equal(values, x)
    assert values.dtype == (np.uint8 if codec.view.kind == "image" else np.float32)
    assert stamp == (STAMP if codec.stamped else None)
    sent = codec.encode(x, STAMP)                              # what a node publishes: bytes or the message
    data = sent if isinstance(sent, bytes) else bytes(serialize_message(sent))
    for received in (data, sent):                             # a raw subscription, or a message object
        got, got_stamp, checked = codec.decode(received)
        np.testing.assert_array_equal(got, x)
        assert got_stamp == stamp and checked == (codec.decodes_raw and isinstance(received, bytes))
    assert codec.rejected == {}


@pytest.mark.parametrize("msgtype", TYPES)
def test_fast_paths_equal_the_slow_paths(msgtype):
    """Template bytes = the canonical serialisation of to_msg's message (what a stock publisher sends); a raw read
    = deserialise + from_msg, for canonical bytes and for rclpy's own (trailing bytes, uninitialised padding).
    With fast off every encode builds the message and every raw decode deserialises, counted."""
    spec = _spec(msgtype)
    fast, slow = codec_for(spec), codec_for(spec, fast=False)
    assert slow.template is None and slow.decoder is None and not slow.encodes_raw and not slow.decodes_raw
    if fast.wire_dtype is not None:
        assert fast.encodes_raw and fast.decodes_raw, f"{msgtype}: no fast path found"
    cls = fast.message_class
    for k in range(10):
        x = _values(fast, k)
        stamp = k * 987_654_321_987 + 5
        msg = fast.to_msg(x, stamp)
        ref = bytes(serialize_message(msg))
        canonical = canonical_bytes(msg, ref)
        out = fast.encode(x, stamp)
        if fast.encodes_raw:
            assert out == canonical
        else:
            assert out == msg
        assert slow.encode(x, stamp) == msg
        want = fast.from_msg(deserialize_message(ref, cls))
        for data in (canonical, ref):
            for codec in (fast, slow):
                got = codec.decode(data)
                np.testing.assert_array_equal(got[0], want[0])
                assert got[0].dtype == want[0].dtype and got[1] == want[1]
                assert got[2] == (codec is fast and fast.decodes_raw)
    assert fast.slow_encodes == (0 if fast.encodes_raw else 10) and slow.slow_encodes == 10
    assert fast.slow_decodes == (0 if fast.decodes_raw else 20) and slow.slow_decodes == 20


# ---------------------------------------------------------------------------------------------- hostile input
@pytest.mark.parametrize("msgtype", TYPES)
def test_hostile_messages_are_rejected_and_counted(msgtype):
    spec = _spec(msgtype)
    codec = codec_for(spec)
    x = _values(codec)
    image = codec.view.kind == "image"
    length = "wrong_size" if image else "wrong_length"
    # wrong length: never encoded; a message of another length is refused (raw bytes and message objects; a
    # TwistStamped has no length: it always holds every axis)
    assert _reason(codec.encode, np.zeros(np.asarray(x).size + 1, np.float32), 0) == length
    fixed_size = msgtype == A.TWIST_STAMPED
    if not fixed_size:
        bigger = codec_for(_other_size(spec))
        longer = bigger.to_msg(_values(bigger), STAMP)
        assert _reason(codec.decode, bytes(serialize_message(longer))) == length
        assert _reason(codec.decode, longer) == length
    # NaN / Inf: never encoded; received, refused by the fast path and the slow one alike
    bad = np.asarray(x, np.float32).copy()
    bad.reshape(-1)[0] = np.nan
    assert _reason(codec.encode, bad, 0) == "non_finite"
    bad.reshape(-1)[0] = np.inf
    assert _reason(codec.to_msg, bad, 0) == "non_finite"
    if codec.decodes_raw:
        data = bytearray(codec.encode(x, STAMP))
        (offset, _, dtype), *_ = codec.template.runs(codec.template.fields[0].name)
        data[offset:offset + dtype.itemsize] = np.asarray([np.inf], dtype).tobytes()
        assert _reason(codec.decode, bytes(data)) == "non_finite"                            # fast path
        assert _reason(codec.from_msg, deserialize_message(bytes(data), codec.message_class)) == "non_finite"
    # another type (an image for a vector view and back), another encoding (images)
    other = _spec(A.LASER_SCAN if image else A.IMAGE)
    wrong = codec_for(other).to_msg(_values(codec_for(other)), STAMP)
    assert _reason(codec.decode, wrong) == "wrong_type"
    if image:
        msg = codec.to_msg(x, STAMP)
        msg.encoding = "bgr8"
        assert _reason(codec.decode, msg) == "wrong_encoding"
        assert _reason(codec.decode, bytes(serialize_message(msg))) == "wrong_encoding"
    # bad stamps: never encoded (builtin_interfaces/Time holds [0, 2**31) s)
    assert _reason(codec.encode, x, -1) == "bad_stamp"
    assert _reason(codec.encode, x, (1 << 31) * 1_000_000_000) == "bad_stamp"
    # garbage bytes: not an AdapterError (the belief node counts them as malformed), never a fast-path read
    with pytest.raises(Exception):  # noqa: B017, PT011 - rclpy raises its own error types
        codec.decode(b"\x00\x01\x00\x00" + b"\xff" * 3)
    assert codec.rejected.get(length) == (1 if fixed_size else 3) and codec.rejected.get("bad_stamp") == 2
    assert codec.rejected.get("non_finite") == (2 if codec.decodes_raw else 1)
    assert codec.rejected.get("wrong_type") == 1
    if image:
        assert codec.rejected.get("wrong_encoding") == 2

"""Message <-> array adapters (f2c_ros.wire.adapters, the view codecs of f2c_ros.wire.codecs) and the scenario
loader (f2c_ros.scenario); no ROS graph."""

from __future__ import annotations

import functools
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from f2c_core.views import ViewSpec
from f2c_ros.scenario import DEFAULT_SCENARIO, QOS_NAMES, ScenarioError, SensorSpec, load_scenario
from f2c_ros.wire import adapters as A
from f2c_ros.wire.codecs import check_spec, codec_for, default_field
from f2c_ros.wire.qos import PROFILE_NAMES, UnknownQosError, qos_profile

SCEN = load_scenario()
CONTACTS_ARRAY = replace(SCEN.sensor("contacts"), type=A.FLOAT32_MULTI_ARRAY)
"""The contacts as a headerless std_msgs/Float32MultiArray (still supported for other scenarios)."""


def _vec(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=n).astype(np.float32)


def _image_spec(shape: tuple[int, int, int], field: str = "") -> SensorSpec:
    view = ViewSpec(name="cam0", kind="image", shape=shape)
    return SensorSpec(view=view, topic="/cam0", type=A.IMAGE, field=field or default_field(A.IMAGE, view))


# ---------------------------------------------------------------------------------------------- scenario
def test_scenario_loads_the_contract():
    assert SCEN.name == "bipedal" and SCEN.tick_hz == 50.0
    assert SCEN.view_names == ["angles", "angular_speeds", "hull_velocity", "contacts", "lidar"]
    assert list(SCEN.sensors) == SCEN.view_names
    assert SCEN.views_path == (DEFAULT_SCENARIO.parent / "bipedal.yaml").resolve()
    assert SCEN.model == (DEFAULT_SCENARIO.parent / "../models/bipedal_f2c.pt").resolve()
    assert (SCEN.sim.mode, SCEN.sim.action_timeout_s, SCEN.sim.max_episode_steps) == ("lockstep", 0.5, 1600)
    assert SCEN.sim.env_id == "BipedalWalker-v3" and SCEN.belief.window_s == 0.015
    assert SCEN.topics.observation == "/f2c/sim/observation" and SCEN.topics.action == "/f2c/action"
    lidar = SCEN.sensor("lidar")
    assert (lidar.type, lidar.field, lidar.rate_hz, lidar.qos, lidar.latency_s) == (A.LASER_SCAN, "ranges", 50.0,
                                                                                   "sensor_data", 0.0)
    assert SCEN.sensor("angles").names == ("hull", "hip1", "knee1", "hip2", "knee2")
    assert SCEN.sensor("angular_speeds").field == "velocity"
    assert SCEN.stamp_ns(3) == 60_000_000


def test_qos_profiles():
    from rclpy.qos import ReliabilityPolicy, qos_profile_sensor_data

    assert qos_profile("sensor_data") is qos_profile_sensor_data
    rel = qos_profile("reliable")
    assert rel.reliability == ReliabilityPolicy.RELIABLE and rel.depth == 100
    with pytest.raises(UnknownQosError, match="unknown QoS"):
        qos_profile("fast")
    assert set(PROFILE_NAMES) == set(QOS_NAMES)              # every name the scenario accepts has its profile


def _write(tmp_path: Path, edit) -> Path:
    doc = yaml.safe_load(DEFAULT_SCENARIO.read_text())
    doc["views"] = str(DEFAULT_SCENARIO.parent / "bipedal.yaml")
    edit(doc)
    path = tmp_path / "scen.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.update(colour="red"), r"unknown top-level field\(s\) \['colour'\]"),
    (lambda d: d["sim"].update(speed=2), r"unknown field\(s\) in `sim`: \['speed'\]"),
    (lambda d: d["sensors"]["lidar"].update(gain=2), r"unknown field\(s\) in sensors.lidar: \['gain'\]"),
    (lambda d: d["sensors"].pop("lidar"), r"view\(s\) \['lidar'\] have no entry in `sensors`"),
    (lambda d: d["sensors"].update(sonar={"topic": "/s", "type": A.LASER_SCAN}), r"sensors \['sonar'\] name no view"),
    (lambda d: d["sensors"]["lidar"].update(type="sensor_msgs/msg/Range"), "unsupported message type"),
    (lambda d: d["sensors"]["angles"].update(field="torque"), "JointState field must be one of"),
    (lambda d: d["sensors"]["angles"].update(names=["a", "b"]), "JointState needs 5 names"),
    (lambda d: d["sensors"]["hull_velocity"].update(field="linear.xyz"), "holds 3 values, the view has 2"),
    (lambda d: d["sensors"]["lidar"].update(dropout=1.5), r"dropout must lie in \[0, 1\]"),
    (lambda d: d["sensors"]["lidar"].update(qos="fast"), "qos must be one of"),
    (lambda d: d["sensors"]["lidar"].update(rate_hz="often"), "rate_hz must be a float"),
    (lambda d: d["sim"].update(mode="turbo"), "sim.mode must be one of"),
    (lambda d: d.update(tick_hz=0), "tick_hz must be a positive number"),
])
def test_scenario_errors_are_clear(tmp_path, edit, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario(_write(tmp_path, edit))


def test_scenario_unknown_view_lists_views():
    with pytest.raises(ScenarioError, match="unknown view 'sonar'; views: \\['angles'"):
        SCEN.sensor("sonar")


def test_per_sensor_defaults(tmp_path):
    scen = load_scenario(_write(tmp_path, lambda d: d["sensors"]["lidar"].update(rate_hz=10, latency_s=0.02,
                                                                                   qos="reliable")))
    lidar, angles = scen.sensor("lidar"), scen.sensor("angles")
    assert (lidar.rate_hz, lidar.latency_s, lidar.qos) == (10.0, 0.02, "reliable")
    assert (angles.rate_hz, angles.noise_std, angles.dropout, angles.latency_s, angles.qos) == (
        50.0, 0.0, 0.0, 0.0, "sensor_data")


# ---------------------------------------------------------------------------------------------- view messages
@pytest.mark.parametrize("view", ["angles", "angular_speeds", "hull_velocity", "contacts", "lidar"])
def test_view_round_trip(view):
    spec = SCEN.sensor(view)
    x = _vec(spec.view.size)
    msg = codec_for(spec).to_msg(x, 1_234_567_890_123)
    assert isinstance(msg, codec_for(spec).message_class)
    values, stamp = codec_for(spec).from_msg(msg)
    assert values.dtype == np.float32
    np.testing.assert_array_equal(values, x)
    assert stamp == 1_234_567_890_123 and msg.header.frame_id == view
    if spec.type == A.VIEW_STATE:
        assert list(msg.names) == list(spec.names) == ["leg1", "leg2"]
    if spec.type == A.JOINT_STATE:
        assert list(msg.name) == list(spec.names)
        other = [f for f in ("position", "velocity", "effort") if f != spec.field]
        assert all(len(getattr(msg, f)) == 0 for f in other)


def test_float32_multiarray_round_trip_is_headerless():
    x = _vec(2)
    msg = codec_for(CONTACTS_ARRAY).to_msg(x, 1_234_567_890_123)
    values, stamp = codec_for(CONTACTS_ARRAY).from_msg(msg)
    np.testing.assert_array_equal(values, x)
    assert stamp is None  # headerless
    assert msg.layout.dim[0].label == "contacts" and msg.layout.dim[0].size == 2


def test_view_state_names_reorder_and_default_field():
    spec = SCEN.sensor("contacts")
    assert spec.type == A.VIEW_STATE and spec.field == "data" == default_field(A.VIEW_STATE, spec.view)
    msg = codec_for(spec).to_msg([1.0, 0.0], 7)
    msg.names, msg.data = ["leg2", "leg1"], [0.0, 1.0]
    np.testing.assert_array_equal(codec_for(spec).from_msg(msg)[0], [1.0, 0.0])
    msg.names = []                                  # no names: the order as sent
    np.testing.assert_array_equal(codec_for(spec).from_msg(msg)[0], [0.0, 1.0])
    msg.header.frame_id = ""                        # no frame id: accepted (as for the other stamped types)
    assert codec_for(spec).from_msg(msg)[1] == 7
    unnamed = replace(spec, names=())               # a spec without names takes any
    assert codec_for(unnamed).from_msg(codec_for(spec).to_msg([1.0, 1.0], 0))[0].tolist() == [1.0, 1.0]
    with pytest.raises(ScenarioError, match="ViewState field must be 'data'"):
        replace(spec, field="values").check("test")
    with pytest.raises(ScenarioError, match="3 names for 2 values"):
        replace(spec, names=("a", "b", "c")).check("test")


def test_twist_fields():
    view = ViewSpec(name="twist", kind="real", size=6)
    spec = SensorSpec(view=view, topic="/t", type=A.TWIST_STAMPED, field="linear.xyz,angular.xyz")
    x = _vec(6)
    msg = codec_for(spec).to_msg(x, 5)
    assert msg.twist.angular.z == pytest.approx(float(x[5]))
    np.testing.assert_array_equal(codec_for(spec).from_msg(msg)[0], x)
    xy = SCEN.sensor("hull_velocity")
    msg = codec_for(xy).to_msg([1.5, -2.0], 0)
    assert (msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z) == (1.5, -2.0, 0.0)


def test_joint_state_names_reorder():
    spec = SCEN.sensor("angles")
    msg = codec_for(spec).to_msg(np.arange(5, dtype=np.float32), 0)
    msg.name = list(reversed(msg.name))
    msg.position = list(reversed(msg.position))
    np.testing.assert_array_equal(codec_for(spec).from_msg(msg)[0], np.arange(5))
    msg.name = []  # no names: the order as sent
    np.testing.assert_array_equal(codec_for(spec).from_msg(msg)[0], np.arange(5)[::-1])


@pytest.mark.parametrize("shape", [(3, 4, 5), (1, 6, 2)])
def test_image_round_trip(shape):
    spec = _image_spec(shape)
    assert spec.field == ("rgb8" if shape[0] == 3 else "mono8")
    x = np.random.default_rng(1).integers(0, 256, size=shape, dtype=np.uint8)
    msg = codec_for(spec).to_msg(x, 42)
    assert (msg.height, msg.width, msg.step, msg.encoding) == (shape[1], shape[2], shape[2] * shape[0], spec.field)
    values, stamp = codec_for(spec).from_msg(msg)
    assert values.dtype == np.uint8 and stamp == 42
    np.testing.assert_array_equal(values, x)
    # floats in [0, 1] are scaled to 0..255
    np.testing.assert_array_equal(codec_for(spec).from_msg(codec_for(spec).to_msg(x / 255.0, 0))[0], x)


def test_image_with_row_padding():
    spec = _image_spec((3, 2, 2))
    x = np.arange(12, dtype=np.uint8).reshape(3, 2, 2)
    msg = codec_for(spec).to_msg(x, 0)
    rows = np.frombuffer(bytes(msg.data), np.uint8).reshape(2, 6)
    msg.step = 8
    msg.data = np.concatenate([rows, np.zeros((2, 2), np.uint8)], 1).tobytes()
    np.testing.assert_array_equal(codec_for(spec).from_msg(msg)[0], x)


# ---------------------------------------------------------------------------------------------- rejections
def _reason(fn, *args) -> str:
    with pytest.raises(A.AdapterError) as info:
        fn(*args)
    assert str(info.value)
    return info.value.reason


def test_every_rejection_reason():
    lidar, angles, contacts = SCEN.sensor("lidar"), SCEN.sensor("angles"), SCEN.sensor("contacts")
    seen = set()

    def check(expected, fn, *args):
        assert _reason(fn, *args) == expected
        seen.add(expected)

    msg = codec_for(lidar).to_msg(_vec(10), 0)
    check("wrong_type", codec_for(angles).from_msg, msg)                         # a LaserScan is no JointState
    check("wrong_type", check_spec, replace(lidar, type="sensor_msgs/msg/Range"))
    msg.ranges = list(_vec(9))
    check("wrong_length", codec_for(lidar).from_msg, msg)
    check("wrong_length", codec_for(lidar).to_msg, _vec(11), 0)                  # never publishes a malformed message
    bad = _vec(10)
    bad[3] = np.nan
    msg.ranges = list(bad)
    check("non_finite", codec_for(lidar).from_msg, msg)
    bad[3] = np.inf
    check("non_finite", codec_for(lidar).to_msg, bad, 0)
    js = codec_for(angles).to_msg(_vec(5), 0)
    js.name = ["a", "b", "c", "d", "e"]
    check("wrong_names", codec_for(angles).from_msg, js)
    fa = codec_for(CONTACTS_ARRAY).to_msg([0.0, 1.0], 0)
    fa.layout.dim[0].label = "lidar"
    check("wrong_label", codec_for(CONTACTS_ARRAY).from_msg, fa)
    vs = codec_for(contacts).to_msg([0.0, 1.0], 0)
    vs.header.frame_id = "lidar"                                          # a ViewState of another view
    check("wrong_label", codec_for(contacts).from_msg, vs)
    spec = _image_spec((3, 4, 5))
    im = codec_for(spec).to_msg(np.zeros((3, 4, 5), np.uint8), 0)
    im.encoding = "bgr8"
    check("wrong_encoding", codec_for(spec).from_msg, im)
    im = codec_for(spec).to_msg(np.zeros((3, 4, 5), np.uint8), 0)
    im.width = 6
    check("wrong_size", codec_for(spec).from_msg, im)
    check("wrong_size", codec_for(spec).to_msg, np.zeros((3, 4, 4), np.uint8), 0)
    from std_msgs.msg import Header

    check("bad_frame_id", A.skip_from_msg, Header())
    check("bad_kind", A.episode_from_msg, A.get_message_class(A.EPISODE_EVENT)(kind=7))
    check("bad_kind", A.episode_to_msg, A.EpisodeEvent("restart", 3, 0))
    check("bad_stamp", codec_for(lidar).encode, _vec(10), -1)            # never publishes a stamp Time cannot hold
    assert seen == set(A.REASONS)


def test_float32_multiarray_offset_and_missing_layout():
    spec = CONTACTS_ARRAY
    from std_msgs.msg import Float32MultiArray

    values, stamp = codec_for(spec).from_msg(Float32MultiArray(data=[1.0, 0.0]))  # no layout at all: accepted
    np.testing.assert_array_equal(values, [1.0, 0.0])
    assert stamp is None
    msg = codec_for(spec).to_msg([1.0, 1.0], 0)
    msg.layout.data_offset = 1
    msg.data = [9.0, 1.0, 1.0]
    np.testing.assert_array_equal(codec_for(spec).from_msg(msg)[0], [1.0, 1.0])


# ---------------------------------------------------------------------------------------------- contract topics
def test_contract_topic_round_trips():
    obs = _vec(24)
    o, s = A.observation_from_msg(A.observation_to_msg(obs, 20_000_000), 24)
    np.testing.assert_array_equal(o, obs)
    assert s == 20_000_000
    assert _reason(A.observation_from_msg, A.observation_to_msg(obs, 0), 23) == "wrong_length"

    a = np.array([0.5, -1.0, 0.25, 1.0], np.float32)
    msg = A.action_to_msg(a, 40_000_000)
    assert list(msg.name) == ["hip1", "knee1", "hip2", "knee2"] and len(msg.position) == 0
    got, s = A.action_from_msg(msg)
    np.testing.assert_array_equal(got, a)
    assert s == 40_000_000
    msg.name = ["knee2", "hip2", "knee1", "hip1"]
    np.testing.assert_array_equal(A.action_from_msg(msg)[0], a[::-1])
    assert _reason(A.action_to_msg, [0.0, 0.0, 0.0], 0) == "wrong_length"
    reused = A.ActionMessage()                         # the hot-loop form: one message refilled
    first = reused.fill(a, 40_000_000)
    assert first == A.action_to_msg(a, 40_000_000)
    second = reused.fill(-a, stamp=A.ns_to_stamp(60_000_000))
    assert second is first and second == A.action_to_msg(-a, 60_000_000)
    assert _reason(reused.fill, [0.0, np.inf, 0.0, 0.0], 0) == "non_finite"

    mean, var = _vec(6), np.abs(_vec(6, 1)) + 0.1
    views, fused = SCEN.view_names, [True, False, True, True, False]
    msg = A.belief_to_msg(mean, var, 60_000_000, tick=2**40 + 3, episode=7, views=views, fused=fused,
                          frame_id="bipedal")
    assert isinstance(msg, A.get_message_class(A.BELIEF))
    assert (msg.header.frame_id, msg.tick, msg.episode, list(msg.views), list(msg.fused)) == (
        "bipedal", 2**40 + 3, 7, views, fused)
    b = A.belief_from_msg(msg, 6, views)
    np.testing.assert_array_equal(b.mean, mean)
    np.testing.assert_array_equal(b.variance, var.astype(np.float64))
    assert b.mean.dtype == np.float32 and b.variance.dtype == np.float64
    assert (b.stamp_ns, b.tick, b.episode, b.views, b.fused.tolist(), b.frame_id) == (
        60_000_000, 2**40 + 3, 7, tuple(views), fused, "bipedal")
    var64 = np.exp(np.array([-3.3, 0.1, 2.7, -0.9, 1.234567, 0.5]))    # float64 variances stay float64, exactly
    np.testing.assert_array_equal(np.asarray(A.belief_to_msg(mean, var64, 0).variance), var64)
    np.testing.assert_array_equal(A.belief_from_msg(A.belief_to_msg(mean, var64, 0)).variance, var64)
    plain = A.belief_from_msg(A.belief_to_msg(mean, var, 0))           # no views: none fused
    assert plain.views == () and plain.fused.shape == (0,) and (plain.tick, plain.episode, plain.frame_id) == (0, 0, "")

    r = A.reward_from_msg(A.reward_to_msg(-0.25, -3.5, True, 80_000_000))
    assert (r.reward, r.episode_return, r.done, r.stamp_ns) == (-0.25, -3.5, True, 80_000_000)
    assert not A.reward_from_msg(A.reward_to_msg(1.0, 1.0, False, 0)).done

    ret = -104.12345678901234
    for ev in (A.EpisodeEvent("start", 3, 100), A.EpisodeEvent("end", 3, 200, ret, 1600)):
        msg = A.episode_to_msg(ev)
        assert isinstance(msg, A.get_message_class(A.EPISODE_EVENT))
        assert A.episode_from_msg(msg) == ev
    start = A.episode_to_msg(A.EpisodeEvent("start", 7, 20_000_000))
    assert (start.kind, start.START, start.episode, start.episode_return, start.steps) == (0, 0, 7, 0.0, 0)
    assert A.stamp_to_ns(start.header.stamp) == 20_000_000
    end = A.episode_to_msg(A.EpisodeEvent("end", 7, 0, ret, 42))
    assert (end.kind, end.END, end.episode, end.episode_return, end.steps) == (1, 1, 7, ret, 42)   # exact return

    # a skip announcement is the header the view's message would have carried at that tick
    skip = A.skip_to_msg("lidar", 120_000_000)
    assert skip == codec_for(SCEN.sensor("lidar")).to_msg(np.zeros(10, np.float32), 120_000_000).header
    assert A.skip_from_msg(skip) == ("lidar", 120_000_000)
    from std_msgs.msg import Header

    assert _reason(A.skip_from_msg, Header()) == "bad_frame_id"
    assert _reason(A.skip_from_msg, A.clock_to_msg(0)) == "wrong_type"

    assert A.clock_from_msg(A.clock_to_msg(3_000_000_007)) == 3_000_000_007
    stamp = A.ns_to_stamp(3_000_000_007)
    assert (stamp.sec, stamp.nanosec) == (3, 7) and A.stamp_to_ns(stamp) == 3_000_000_007



# ---------------------------------------------------------------------------------------------- hostile messages
def _belief(**kw):
    base = dict(tick=5, episode=1, views=SCEN.view_names, fused=[True] * 5, frame_id="bipedal")
    base.update(kw)
    return A.belief_to_msg(np.zeros(4, np.float32), np.ones(4), 20_000_000, **base)


@pytest.mark.parametrize("edit, reason", [
    (lambda m: setattr(m, "mean", [0.0] * 3), "wrong_length"),                    # 3 means for D = 4
    (lambda m: setattr(m, "variance", [1.0] * 5), "wrong_length"),                # 5 variances
    (lambda m: setattr(m, "variance", []), "wrong_length"),
    (lambda m: setattr(m, "fused", [True] * 4), "wrong_length"),                  # 4 flags for 5 views
    (lambda m: setattr(m, "mean", [0.0, float("nan"), 0.0, 0.0]), "non_finite"),
    (lambda m: setattr(m, "variance", [1.0, 1.0, float("inf"), 1.0]), "non_finite"),
    (lambda m: setattr(m, "views", ["angles", "lidar", "contacts", "hull_velocity", "angular_speeds"]),
     "wrong_names"),                                                             # the views in another order
    (lambda m: setattr(m, "views", ["a", "b", "c", "d", "e"]), "wrong_names"),
])
def test_a_hostile_belief_is_rejected(edit, reason):
    msg = _belief()
    A.belief_from_msg(msg, 4, SCEN.view_names)                                    # fine as built
    edit(msg)
    assert _reason(A.belief_from_msg, msg, 4, SCEN.view_names) == reason


def test_belief_to_msg_never_builds_a_malformed_belief():
    assert _reason(A.belief_to_msg, np.zeros(4, np.float32), np.ones(3), 0) == "wrong_length"
    assert _reason(A.belief_to_msg, [0.0, np.nan], np.ones(2), 0) == "non_finite"
    assert _reason(A.belief_to_msg, [0.0, 1e39], np.ones(2), 0) == "non_finite"   # inf in float32
    assert _reason(A.belief_to_msg, np.zeros(2), [1.0, np.inf], 0) == "non_finite"
    for kw, reason in ((dict(views=["a", "b"], fused=[True]), "wrong_length"), (dict(tick=-1), "wrong_type"),
                       (dict(episode=2**32), "wrong_type"), (dict(tick=1.5), "wrong_type")):
        assert _reason(functools.partial(A.belief_to_msg, **kw), np.zeros(2), np.ones(2), 0) == reason, kw
    assert _reason(A.belief_from_msg, A.action_to_msg(np.zeros(4), 0)) == "wrong_type"   # a JointState


def test_a_hostile_episode_event_is_rejected():
    cls = A.get_message_class(A.EPISODE_EVENT)
    for kind in (2, 255):
        assert _reason(A.episode_from_msg, cls(kind=kind, episode=3)) == "bad_kind"
    for ret in (float("nan"), float("inf"), -float("inf")):
        assert _reason(A.episode_from_msg, cls(kind=cls.END, episode=3, episode_return=ret, steps=10)) == "non_finite"
        assert _reason(A.episode_from_msg, cls(kind=cls.START, episode=3, episode_return=ret)) == "non_finite"
        assert _reason(A.episode_to_msg, A.EpisodeEvent("end", 3, 0, ret, 10)) == "non_finite"
    assert _reason(A.episode_to_msg, A.EpisodeEvent("end", 3, 0, None, 10)) == "non_finite"
    assert _reason(A.episode_to_msg, A.EpisodeEvent("end", 3, 0, 1.0, -1)) == "wrong_type"
    assert _reason(A.episode_to_msg, A.EpisodeEvent("start", 2**32, 0)) == "wrong_type"
    from std_msgs.msg import Header

    assert _reason(A.episode_from_msg, Header(frame_id="start 3")) == "wrong_type"        # the old encoding


@pytest.mark.parametrize("edit, reason", [
    (lambda m: setattr(m, "data", [1.0]), "wrong_length"),
    (lambda m: setattr(m, "data", [1.0, 0.0, 1.0]), "wrong_length"),
    (lambda m: setattr(m, "data", [float("nan"), 0.0]), "non_finite"),
    (lambda m: setattr(m, "data", [0.0, float("inf")]), "non_finite"),
    (lambda m: setattr(m, "names", ["left", "right"]), "wrong_names"),
    (lambda m: setattr(m, "names", ["leg1", "leg2", "leg3"]), "wrong_names"),
    (lambda m: setattr(m.header, "frame_id", "lidar"), "wrong_label"),
])
def test_a_hostile_view_state_is_rejected(edit, reason):
    spec = SCEN.sensor("contacts")
    msg = codec_for(spec).to_msg([1.0, 0.0], 5)
    edit(msg)
    assert _reason(codec_for(spec).from_msg, msg) == reason
    assert _reason(codec_for(spec).to_msg, [1.0, np.nan], 0) == "non_finite"
    assert _reason(codec_for(spec).to_msg, [1.0], 0) == "wrong_length"

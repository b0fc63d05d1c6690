"""The sensor_msgs/Image codec (f2c_ros/wire/codecs/image.py) on the Metaworld camera views: an accepted image is the
rendered frame byte for byte (rgb8, 84 x 84, step 252, HWC, stamped with the tick, frame_id = the view), and every
rejection reason (another encoding, another height / width, a step shorter than a row, a truncated or overlong data
field, another type) is refused from message objects and raw CDR alike and counted, by the codec and by the belief
core as the belief node counts any rejection. (The registry-wide round trips and hostile messages are
tests/test_codecs.py's.)"""
from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")   # before mujoco is imported (as sim_bridges.metaworld.env does)

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from f2c_core.config_files import config_path  # noqa: E402
from f2c_core.views import ViewSpec  # noqa: E402
from f2c_ros.belief_core import BeliefCore  # noqa: E402
from f2c_ros.scenario import SensorSpec, load_scenario  # noqa: E402
from f2c_ros.wire import adapters as A  # noqa: E402
from f2c_ros.wire.codecs import codec_for  # noqa: E402

SCEN = load_scenario(config_path("metaworld_ros.yaml"))
VIEW = "cam_corner"
SPEC = SCEN.sensor(VIEW)
STAMP = 37 * 12_500_000            # tick 37 at 80 Hz


@pytest.fixture(scope="module")
def frames():
    """The three cameras' frames of a reset and one step of drawer-close (configuration 3), as rendered."""
    from sim_bridges.metaworld.env import MetaworldCamerasEnv

    env = MetaworldCamerasEnv("drawer-close-v3")
    try:
        obs0, _ = env.reset(seed=3)
        obs1, *_ = env.step(np.array([0.5, -0.3, 0.2, 1.0], np.float32))
    finally:
        env.close()
    return [obs0, obs1]


def _reason(fn, *args) -> str:
    with pytest.raises(A.AdapterError) as info:
        fn(*args)
    assert str(info.value)
    return info.value.reason


def test_an_accepted_image_is_the_rendered_frame_byte_for_byte(frames):
    codec = codec_for(SPEC)
    assert codec.field == "rgb8" and not codec.encodes_raw and not codec.decodes_raw      # the message path
    for obs in frames:
        for view in SCEN.view_names:
            frame = obs[view]
            assert frame.dtype == np.uint8 and frame.shape == (3, 84, 84)
            msg = codec_for(SCEN.sensor(view)).encode(frame, STAMP)
            assert isinstance(msg, codec.message_class)
            assert (msg.height, msg.width, msg.step, msg.encoding, msg.is_bigendian) == (84, 84, 252, "rgb8", 0)
            assert msg.header.frame_id == view and A.stamp_to_ns(msg.header.stamp) == STAMP
            assert bytes(msg.data) == frame.transpose(1, 2, 0).tobytes()        # HWC, rows not padded
            raw = bytes(serialize_message(msg))
            reader = codec_for(SCEN.sensor(view))
            for received in (raw, msg, deserialize_message(raw, codec.message_class)):
                got, stamp, checked = reader.decode(received)
                assert got.dtype == np.uint8 and got.flags.c_contiguous and not checked
                assert got.tobytes() == frame.tobytes() and stamp == STAMP
            assert reader.rejected == {} and reader.slow_decodes == 1
    # pixel levels of another integer type go out unchanged; floats are [0, 1]
    frame = frames[0][VIEW]
    assert bytes(codec.to_msg(frame.astype(np.int64), 0).data) == bytes(codec.to_msg(frame, 0).data)
    assert bytes(codec.to_msg(frame / 255.0, 0).data) == bytes(codec.to_msg(frame, 0).data)


def _hostile(frame) -> dict[str, list]:
    """reason -> messages an rgb8 84 x 84 view must refuse with it."""
    codec = codec_for(SPEC)

    def msg(**fields):
        m = codec.to_msg(frame, STAMP)
        for k, v in fields.items():
            setattr(m, k, v)
        return m

    data = frame.transpose(1, 2, 0).tobytes()
    lidar = codec_for(SensorSpec(ViewSpec("lidar", "real", 10), "/lidar", A.LASER_SCAN, "ranges"))
    return {
        "wrong_encoding": [msg(encoding="bgr8"), msg(encoding="mono8"), msg(encoding="RGB8"),
                           msg(encoding="rgba8", step=336, data=np.zeros(84 * 336, np.uint8).tobytes())],
        "wrong_size": [msg(height=83, data=data[:-252]), msg(width=85, step=255, data=bytes(255 * 84)),
                       msg(height=0, width=0, step=0, data=b""), msg(step=251, data=data[:251 * 84])],
        "wrong_length": [msg(data=data[:-1]), msg(data=data + b"\x00"), msg(data=data[:-252]),
                         msg(data=data + bytes(252)), msg(data=b""), msg(step=253)],
        "wrong_type": [lidar.to_msg(np.zeros(10, np.float32), STAMP)],
    }


def test_each_rejection_reason_is_refused_and_counted(frames):
    frame = frames[0][VIEW]
    codec = codec_for(SPEC)
    want: dict[str, int] = {}
    for reason, msgs in _hostile(frame).items():
        for m in msgs:
            assert _reason(codec.decode, m) == reason, (reason, m)
            assert _reason(codec.from_msg, m) == reason
            want[reason] = want.get(reason, 0) + 1
            if reason != "wrong_type":                   # the raw bytes of the same message: deserialised, refused
                assert _reason(codec.decode, bytes(serialize_message(m))) == reason
                want[reason] += 1
    assert codec.rejected == want
    assert set(want) == {"wrong_encoding", "wrong_size", "wrong_length", "wrong_type"}
    # never encoded: another number of values, NaN, a stamp outside builtin_interfaces/Time
    assert _reason(codec.encode, frame[:, :-1], STAMP) == "wrong_size"
    assert _reason(codec.encode, np.full(frame.shape, np.nan), STAMP) == "non_finite"
    assert _reason(codec.encode, frame, -1) == "bad_stamp"


def test_rows_padded_by_the_sender_are_accepted(frames):
    """A stock camera driver may pad rows (step > W C): the padding is dropped, whatever it holds."""
    frame = frames[1][VIEW]
    codec = codec_for(SPEC)
    m = codec.to_msg(frame, STAMP)
    rows = frame.transpose(1, 2, 0).reshape(84, 252)
    padded = np.concatenate([rows, np.random.default_rng(0).integers(0, 256, (84, 4), dtype=np.uint8)], 1)
    m.step, m.data = 256, padded.tobytes()
    for received in (m, bytes(serialize_message(m))):
        got, stamp, _ = codec.decode(received)
        assert got.tobytes() == frame.tobytes() and stamp == STAMP
    assert codec.rejected == {}


class _Filter:
    """A stand-in belief filter over the scenario's views (the core's bookkeeping only)."""

    view_names = list(SCEN.view_names)
    latent_dim, action_dim, clamp_hits = 2, 4, 0

    def reset(self):
        pass

    def step_views(self, prev_action, views, mask):
        return np.zeros(2, np.float32), np.zeros(2, np.float32)


def test_the_belief_core_counts_the_codecs_rejections(frames):
    """The belief node hands a refused message's reason to its core (f2c_ros.nodes.belief_node: decode raises, the
    reason goes to BeliefCore.on_view): counted per view and reason, reported in /diagnostics, never buffered; a good
    frame is buffered as the uint8 frame itself."""
    frame = frames[0][VIEW]
    core = BeliefCore(SCEN.views, _Filter(), SCEN.belief.window_s, SCEN.belief.max_future_s)
    codec = codec_for(SPEC)
    counts: dict[str, int] = {}
    for reason, msgs in _hostile(frame).items():
        for m in msgs:
            try:
                values, stamp, checked = codec.decode(bytes(serialize_message(m)) if reason != "wrong_type" else m)
            except A.AdapterError as err:
                values, stamp, checked = err.reason, None, False
            assert core.on_view(VIEW, values, stamp, 0, STAMP, checked) == reason
            counts[reason] = counts.get(reason, 0) + 1
    h = core.health[VIEW]
    assert h.rejected == counts and h.accepted == 0 and h.received == sum(counts.values())
    values, stamp, checked = codec.decode(bytes(serialize_message(codec.to_msg(frame, STAMP))))
    assert core.on_view(VIEW, values, stamp, 1, STAMP, checked) is None
    core.tick(STAMP)
    assert core.present(STAMP)[SCEN.view_index(VIEW)]
    assert core._buf[SCEN.view_index(VIEW)].dtype == np.uint8
    assert core._buf[SCEN.view_index(VIEW)].tobytes() == frame.tobytes()
    (status,) = [s for s in core.diagnostics(2) if s.name == VIEW]
    assert status.values["rejected"] == str(sum(counts.values()))
    assert {k: status.values[f"rejected_{k}"] for k in counts} == {k: str(v) for k, v in counts.items()}

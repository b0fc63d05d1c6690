"""Ground truth for camera sensors, without a ROS graph (issue 14): the simulator splits a Dict observation into the
image views' frames (published as sensor_msgs/Image on topics.camera/<view>) and the flat vector remainder (the
observation topic: Metaworld's gripper); a camera sensor republishes its view's frames with the usual rate, noise
(uint8: added, rounded, clipped), dropout, latency and pattern options and skip announcements; the launcher and the
ros2 launch file wait for each camera sensor on its frames; the in-process belief wrapper runs the torch filter for
image models. The graph itself: tests/test_metaworld_graph.py."""
from __future__ import annotations

import os
import sys
from dataclasses import replace

os.environ.setdefault("MUJOCO_GL", "egl")   # before mujoco is imported (as sim_bridges.metaworld.env does)

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

from f2c_core.config_files import config_path  # noqa: E402
from f2c_ros.launch.plan import DEFAULT_SCENARIO, LaunchPlan  # noqa: E402
from f2c_ros.nodes.sensor import SensorCore  # noqa: E402
from f2c_ros.scenario import ScenarioError, load_scenario  # noqa: E402
from f2c_ros.wire import adapters as A  # noqa: E402
from f2c_ros.wire.codecs import codec_for  # noqa: E402
from sim_bridges.gym_sim import GymSim, ObservationSplit, tick_messages  # noqa: E402

SCENARIO = config_path("metaworld_ros.yaml")
SCEN = load_scenario(SCENARIO)
TICK_NS = 12_500_000
IMAGES = [v for v in SCEN.views if v.kind == "image"]


def test_the_scenario_is_three_reliable_cameras_at_80_hz():
    from sim_bridges.metaworld.env import MetaworldCamerasEnv

    assert SCEN.name == "metaworld" and SCEN.view_names == ["cam_corner", "cam_corner2", "cam_corner3"]
    env = MetaworldCamerasEnv("drawer-close-v3")
    try:
        assert SCEN.tick_hz == 1.0 / env.sim.dt == 80.0                     # frame_skip 5 x 2.5 ms
    finally:
        env.close()
    for s in SCEN.sensors.values():
        assert (s.type, s.field, s.qos, s.rate_hz) == (A.IMAGE, "rgb8", "reliable", 80.0)
    assert SCEN.belief.window_s < 1 / SCEN.tick_hz and SCEN.belief.max_future_s < 1 / SCEN.tick_hz
    assert SCEN.sim.mode == "lockstep" and SCEN.sim.max_episode_steps == 500
    assert SCEN.sim.action_timeout_s > SCEN.belief.wait_s
    assert SCEN.action.names == ("hand_x", "hand_y", "hand_z", "grip") and not SCEN.action.discrete
    assert SCEN.topics.camera_topic("cam_corner") == "/f2c/sim/camera/cam_corner"
    assert SCEN.model.name == "metaworld_f2c.pt" and SCEN.policy.name == "metaworld_latent_ppo.zip"
    assert load_scenario(DEFAULT_SCENARIO).topics.camera == "/f2c/sim/camera"          # the default elsewhere


# ---------------------------------------------------------------------------------------------- the simulator
def test_the_simulator_splits_the_cameras_from_the_vector_remainder():
    """GymSim of the Metaworld env (task from env_kwargs): each tick's images are the env's frames (uint8), its
    observation the gripper; tick_messages publishes each frame as the view's Image right before the observation."""
    import gymnasium as gym

    sim = GymSim(SCEN.sim.env_id, SCEN.tick_hz, seed=4, episodes=1, max_episode_steps=2, env_kwargs={"task": "hammer"},
                 image_views=IMAGES)
    ref = gym.make(SCEN.sim.env_id, max_episode_steps=2, task="hammer-v3")
    codecs = {v: codec_for(replace(SCEN.sensor(v), topic=SCEN.topics.camera_topic(v))) for v in SCEN.view_names}
    try:
        assert sim.env.unwrapped.task == "hammer-v3" and sim.split.rest == ["gripper"]
        ticks = [sim.start()]
        a = np.array([0.3, -0.2, 0.5, 1.0], np.float32)
        while (t := sim.step(a)) is not None:
            ticks.append(t)
        obs = [ref.reset(seed=4)[0]] + [ref.step(a)[0] for _ in range(2)]
        assert [t.stamp_ns for t in ticks] == [0, TICK_NS, 2 * TICK_NS]
        for t, o in zip(ticks, obs):
            assert list(t.images) == SCEN.view_names
            for v in SCEN.view_names:
                assert t.images[v].dtype == np.uint8 and t.images[v].tobytes() == o[v].tobytes()
            np.testing.assert_array_equal(t.observation, o["gripper"])
            msgs = tick_messages(t, lambda view, frame, stamp: codecs[view].encode(frame, stamp))
            roles = [r for r, _ in msgs]
            assert roles[roles.index("observation") - 3:roles.index("observation")] == \
                [f"camera:{v}" for v in SCEN.view_names]
            for role, m in msgs:
                if role.startswith("camera:"):
                    frame, stamp, _ = codecs[role[7:]].decode(m)
                    assert frame.tobytes() == t.images[role[7:]].tobytes() and stamp == t.stamp_ns
                    assert m.header.frame_id == role[7:]
            assert A.observation_from_msg(dict(msgs)["observation"])[0].tolist() == t.observation.tolist()
        with pytest.raises(ValueError, match="pass encode_image"):
            tick_messages(ticks[0])
    finally:
        sim.close()
        ref.close()


def test_a_flat_simulator_is_untouched_and_a_missing_camera_is_refused():
    from gymnasium import spaces

    from f2c_core.views import ViewSpec

    box = spaces.Box(-1, 1, (5,), np.float32)
    split = ObservationSplit(box)
    x = np.arange(5, dtype=np.float64)
    vec, images = split(x)
    assert vec.dtype == np.float32 and vec.tolist() == x.tolist() and images == {}
    cam = ViewSpec("cam", "image", shape=(3, 4, 4))
    with pytest.raises(ValueError, match="need a Dict observation"):
        ObservationSplit(box, [cam])
    with pytest.raises(ValueError, match="not a uint8 Box"):
        ObservationSplit(spaces.Dict({"cam": spaces.Box(0, 1, (3, 4, 4), np.float32)}), [cam])
    with pytest.raises(ValueError, match="not a uint8 Box"):
        ObservationSplit(spaces.Dict({"other": spaces.Box(0, 255, (3, 4, 4), np.uint8)}), [cam])
    d = ObservationSplit(spaces.Dict({"cam": spaces.Box(0, 255, (3, 4, 4), np.uint8),
                                      "a": spaces.Box(0, 1, (2,), np.float32), "b": spaces.Box(0, 1, (1,))}), [cam])
    vec, images = d({"a": np.array([0.5, 0.25]), "b": np.array([1.0]), "cam": np.ones((3, 4, 4), np.uint8)})
    assert vec.tolist() == [0.5, 0.25, 1.0] and images["cam"].dtype == np.uint8


# ---------------------------------------------------------------------------------------------- the camera sensor
def _frame(t: int) -> np.ndarray:
    return np.random.default_rng(t).integers(0, 256, (3, 84, 84), dtype=np.uint8)


def _camera(view: str = "cam_corner2", **kw) -> SensorCore:
    spec_kw = {k: kw.pop(k) for k in ("rate_hz", "noise_std", "dropout", "latency_s") if k in kw}
    spec = replace(SCEN.sensor(view), **spec_kw)
    return SensorCore(spec, SCEN.tick_hz, SCEN.view_index(view), SCEN.view_names, **kw)


def test_a_camera_sensor_republishes_its_frames():
    core = _camera()
    assert core.image and not core.can_skip
    for t in range(3):
        frame = _frame(t)
        (r,) = core.on_image(frame, t * TICK_NS)
        assert r.stamp_ns == t * TICK_NS and r.values.dtype == np.uint8 and r.values.tobytes() == frame.tobytes()
        frame[:] = 0
        assert r.values.any()                                               # a copy
    assert core.on_image(_frame(2), 2 * TICK_NS) == []                      # a duplicate stamp is ignored
    with pytest.raises(A.AdapterError) as err:
        core.on_image(np.zeros((3, 84, 83), np.uint8), 5 * TICK_NS)
    assert err.value.reason == "wrong_size"
    with pytest.raises(A.AdapterError) as err:
        core.on_image(np.zeros((3, 84, 84), np.float32), 5 * TICK_NS)
    assert err.value.reason == "wrong_type"
    with pytest.raises(TypeError, match="on_image"):
        core.on_observation(np.zeros(1, np.float32), 5 * TICK_NS)
    with pytest.raises(ScenarioError, match="needs `indices`"):
        from f2c_core.views import ViewSpec

        SensorCore(replace(SCEN.sensor("cam_corner"), view=ViewSpec("v", "real", 2), type=A.JOINT_STATE,
                           field="position"), 80.0, 0, ["v"])


def test_camera_noise_is_gaussian_in_pixel_levels_rounded_clipped_and_seeded():
    kw = {"noise_std": 8.0, "dropout": 0.25}
    runs = []
    for seed in (1, 1, 2):
        core = _camera(noise_seed=seed, **kw)
        runs.append({r.stamp_ns: r.values for t in range(80) for r in core.on_image(_frame(t), t * TICK_NS)
                     if not r.skipped})
        assert core.counters["skips"] + core.counters["sent"] == 80
    a, b, c = runs
    assert a.keys() == b.keys() and all(a[k].tobytes() == b[k].tobytes() for k in a) and a.keys() != c.keys()
    assert 0.15 < 1 - len(a) / 80 < 0.35                                     # dropout rate
    for stamp, x in a.items():
        frame = _frame(stamp // TICK_NS)
        assert x.dtype == np.uint8 and x.shape == frame.shape
        err = x.astype(np.int64) - frame
        inside = (frame > 40) & (frame < 215)                               # far from the clip
        assert abs(err[inside].mean()) < 0.3 and 7.5 < err[inside].std() < 8.5
        assert (x[frame >= 250] > 128).all() and (x[frame <= 5] < 128).all()     # clipped, not wrapped round
        assert x.max() == 255 and x.min() == 0
    rng = np.random.default_rng([1, SCEN.view_index("cam_corner2"), 0])     # the sensors' per-tick seeding
    assert rng.random() >= 0.25 and 0 in a                                    # (tick 0 was not dropped)
    want = np.clip(np.rint(_frame(0) + rng.normal(0.0, 8.0, size=(3, 84, 84))), 0, 255).astype(np.uint8)
    assert a[0].tobytes() == want.tobytes()


def test_a_camera_sensor_decimates_masks_delays_and_announces_skips():
    core = _camera(rate_hz=40.0)                                              # every other tick
    out = [(r.stamp_ns // TICK_NS, r.skipped) for t in range(6) for r in core.on_image(_frame(t), t * TICK_NS)]
    assert out == [(t, t % 2 == 1) for t in range(6)] and core.can_skip
    core = _camera(latency_s=0.02)                                            # 1.6 ticks: out at the clock of t + 2
    sent = []
    for t in range(5):
        sent += [(t, r.stamp_ns // TICK_NS) for r in core.on_clock(t * TICK_NS)]
        sent += [(t, r.stamp_ns // TICK_NS) for r in core.on_image(_frame(t), t * TICK_NS)]
    assert sent == [(t + 2, t) for t in range(3)]
    # a pattern: the sensor sends exactly the ticks MissingViews leaves its view (f2c_core.missing.episode_mask)
    from f2c_core.missing import episode_mask

    T, seed = 10, 5
    core = _camera(pattern="random_k:1", pattern_seed=seed, horizon=T)
    core.on_episode(A.EpisodeEvent("start", 0, 0))
    got = [(r.stamp_ns // TICK_NS, r.skipped) for t in range(T + 1) for r in core.on_image(_frame(t), t * TICK_NS)]
    mask = episode_mask("random_k:1", seed, 0, T, 3, rows=T + 1)[:T + 1, SCEN.view_index("cam_corner2")]
    assert got == [(t, not mask[t]) for t in range(T + 1)] and 0 < mask.sum() < T + 1


# ---------------------------------------------------------------------------------------------- launching
def test_the_launchers_wait_for_each_camera_sensor_on_its_frames(monkeypatch, tmp_path):
    """f2c launch: the simulator is f2c-sim-metaworld's module; tick 0 waits for the observation's subscribers (no
    vector view here: the recorder only) and, per camera topic, its sensor (+ the recorder); a scenario without
    images gets no camera argument. The ros2 launch file passes the same."""
    from .test_launch_plan import _load_launch_file, _run_graph

    for record, want in ((None, (0, 1)), (tmp_path / "bag", (1, 2))):
        procs = {p.name: p.argv for p in LaunchPlan.from_scenario(SCENARIO, record=record).processes()}
        assert set(procs) >= {"belief", "policy", "sim", *(f"sensor:{v}" for v in SCEN.view_names)}
        sim = procs["sim"]
        assert sim[:3] == [sys.executable, "-m", "sim_bridges.metaworld.node"]
        assert f"min_subscribers:={want[0]}" in sim and f"min_camera_subscribers:={want[1]}" in sim, sim
    bipedal = next(p for p in LaunchPlan.from_scenario(DEFAULT_SCENARIO).processes() if p.name == "sim").argv
    assert not any(a.startswith("min_camera_subscribers") for a in bipedal)
    mod = _load_launch_file(monkeypatch, "bipedal.launch.py")
    actions = _run_graph(mod, scenario=str(SCENARIO), record=str(tmp_path / "bag2"), mode="")
    nodes = {a.kwargs["name"]: a.kwargs for a in actions if type(a).__name__ == "Node"}
    assert nodes["f2c_sim"]["executable"] == "f2c-sim-metaworld"
    sim = nodes["f2c_sim"]["parameters"][0]
    assert (sim["min_subscribers"], sim["min_camera_subscribers"], sim["min_clock_subscribers"]) == (1, 2, 2)
    assert sim["mode"] == "lockstep"
    sumo = _run_graph(mod, scenario=str(config_path("sumo_ros.yaml")), record="", mode="")
    assert "min_camera_subscribers" not in next(a for a in sumo if a.kwargs.get("name") == "f2c_sim").kwargs[
        "parameters"][0]


def test_the_metaworld_node_refuses_another_scenario_and_offers_the_task():
    from sim_bridges.metaworld.node import ENV_PARAMETERS, check_scenario
    from sim_bridges.sim_node import parameter_table

    check_scenario(SCEN)
    with pytest.raises(ScenarioError, match="not the Metaworld cameras env"):
        check_scenario(load_scenario(DEFAULT_SCENARIO))
    assert [n for n, _, _ in ENV_PARAMETERS] == ["task"] and ENV_PARAMETERS[0][1] == "drawer-close-v3"
    table = {n: d for n, d, _ in parameter_table(SCEN)}
    assert table["min_subscribers"] == 0 and table["min_camera_subscribers"] == 1
    assert {n: d for n, d, _ in parameter_table(load_scenario(DEFAULT_SCENARIO))}["min_subscribers"] == 5


# ---------------------------------------------------------------------------------------------- in process
def test_the_in_process_belief_of_an_image_model_is_the_torch_filter(tmp_path):
    """make_multiview_env(config/metaworld.yaml, representation=<image MV-SSM>): BeliefObservation runs
    TorchBeliefFilter (the belief node's filter for image models) on the uint8 frames, missing views not given."""
    from f2c_core.checkpoint import load_model, save_checkpoint
    from f2c_core.mvssm import MVSSM, ModelConfig
    from f2c_ros.belief_core import TorchBeliefFilter
    from sim_bridges.multiview import make_multiview_env

    torch.manual_seed(0)
    save_checkpoint(tmp_path / "m.pt", MVSSM(SCEN.views, 4, ModelConfig(latent_dim=8, hidden_dim=16,
                                                                       image_channels=4)), "f2c", {})
    env = make_multiview_env(SCEN.views_path, "random_k:1", 2, representation=tmp_path / "m.pt",
                             max_episode_steps=3, env_kwargs={"task": "drawer-close-v3"})
    raw = make_multiview_env(SCEN.views_path, "random_k:1", 2, max_episode_steps=3,
                             env_kwargs={"task": "drawer-close-v3"})
    model, _ = load_model(tmp_path / "m.pt", expected_views=SCEN.views)
    filt = TorchBeliefFilter(model)
    try:
        assert isinstance(env.get_wrapper_attr("filter"), TorchBeliefFilter)
        obs, _ = env.reset(seed=2)
        views, info = raw.reset(seed=2)
        filt.reset()
        prev = np.zeros(4, np.float32)
        a = np.array([0.4, 0.1, -0.3, 0.7], np.float32)
        for _ in range(3):
            mask = info["view_mask"]
            assert all(views[v].dtype == np.uint8 for v in SCEN.view_names) and not mask.all()
            mean, _ = filt.step_views(prev, {v: (views[v] if mask[k] else None)
                                             for k, v in enumerate(SCEN.view_names)}, mask)
            np.testing.assert_array_equal(obs, mean)
            obs, *_ = env.step(a)
            views, _, _, _, info = raw.step(a)
            prev = a
    finally:
        env.close()
        raw.close()

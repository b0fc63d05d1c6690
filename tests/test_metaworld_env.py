"""The Metaworld cameras env (sim_bridges.metaworld.env): each camera image is MuJoCo's own render of Metaworld's
configuration (byte for byte), upright, reproducible per seed; the paper's 8 tasks exist; the gripper state; the
env and the multi-view stack of config/metaworld.yaml (image views passed through, the gripper as an extra) pass
gymnasium's env checker. Few steps at 84x84: MuJoCo renders on the CPU here (llvmpipe)."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")   # before mujoco is imported (as sim_bridges.metaworld.env does)

import gymnasium as gym  # noqa: E402
import metaworld  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from metaworld.env_dict import ALL_V3_ENVIRONMENTS  # noqa: E402

from f2c_core.config_files import config_path  # noqa: E402
from sim_bridges.metaworld.env import (  # noqa: E402
    CAMERAS,
    ENV_ID,
    GRIPPER_KEY,
    MAX_EPISODE_STEPS,
    N_CONFIGS,
    PAPER_TASKS,
    MetaworldCamerasEnv,
    task_name,
    view_name,
)
from sim_bridges.multiview import load_scenario, make_multiview_env  # noqa: E402

METAWORLD_YAML = config_path("metaworld.yaml")
TASK = "drawer-close-v3"
S = 84


@pytest.fixture(scope="module")
def env():
    e = MetaworldCamerasEnv(TASK)
    try:
        yield e
    finally:
        e.close()


def fast_renderer(model: mujoco.MjModel) -> mujoco.Renderer:
    """A plain mujoco renderer with the env's documented settings: no multisampling, shadows or reflections."""
    model.vis.quality.offsamples = 0
    r = mujoco.Renderer(model, S, S)
    r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    return r


def upright(image: np.ndarray) -> np.ndarray:
    """The orientation fix of the three corner cameras (all upside down in Metaworld): a 180-degree rotation."""
    return image[::-1, ::-1]


def direct_views(renderer: mujoco.Renderer, data: mujoco.MjData) -> dict[str, np.ndarray]:
    out = {}
    for cam in CAMERAS:
        renderer.update_scene(data, camera=cam)
        out[view_name(cam)] = upright(renderer.render()).transpose(2, 0, 1)
    return out


def assert_same_images(a: dict, b: dict) -> None:
    for cam in CAMERAS:
        k = view_name(cam)
        assert a[k].dtype == b[k].dtype == np.uint8 and a[k].shape == b[k].shape == (3, S, S), k
        assert np.array_equal(a[k], b[k]), f"{k}: {(a[k] != b[k]).sum()} bytes differ"


def hand_geoms(model: mujoco.MjModel) -> list[int]:
    hand = model.body("hand").id

    def below_hand(b: int) -> bool:
        while b:
            if b == hand:
                return True
            b = model.body_parentid[b]
        return False

    return [g for g in range(model.ngeom) if below_hand(model.geom_bodyid[g])]


def test_the_corner_cameras_are_upside_down_in_metaworld(env):
    """The finding the orientation fix rests on: each corner camera's image-up axis points down in the world."""
    assert env.upside_down == dict.fromkeys(CAMERAS, True)
    m, d = env.sim.model, env.sim.data
    for cam in CAMERAS:
        assert d.cam_xmat[m.camera(cam).id].reshape(3, 3)[2, 1] < -0.5, cam
    top = MetaworldCamerasEnv(TASK, cameras=("topview",))
    try:
        assert top.upside_down == {"topview": False}
    finally:
        top.close()


def test_images_are_mujocos_render_of_metaworlds_configuration(env):
    """Each camera image equals a direct mujoco.Renderer render of a plain Metaworld env set to the same MT1
    configuration (seed 7 -> configuration 7), rotated upright, byte for byte: at reset and after steps."""
    obs, info = env.reset(seed=7)
    assert info["config"] == 7 and env.config == 7
    raw = ALL_V3_ENVIRONMENTS[TASK]()
    raw.set_task(metaworld.MT1(TASK, seed=0).train_tasks[7])
    raw.max_path_length = 10**9
    raw.reset()
    r = fast_renderer(raw.model)
    try:
        assert_same_images(obs, direct_views(r, raw.data))
        rng = np.random.default_rng(0)
        for _ in range(3):
            a = rng.uniform(-1, 1, 4).astype(np.float32)
            obs, reward, terminated, truncated, info = env.step(a)
            state, raw_reward, *_ = raw.step(a)
            assert_same_images(obs, direct_views(r, raw.data))
            assert reward == float(raw_reward) and not terminated and not truncated
            assert obs[GRIPPER_KEY][0] == np.float32(state[3])
            assert isinstance(info["success"], bool)
    finally:
        r.close()
        raw.close()
    # and a direct render on the env's own model and data
    r = fast_renderer(env.sim.model)
    try:
        assert_same_images(obs, direct_views(r, env.sim.data))
    finally:
        r.close()


def test_images_are_upright(env):
    """World up is image up in every camera: when the hand moves up its pixels move to smaller rows (in
    MuJoCo's unrotated render they move down); the floor lies in the bottom half of the corner view."""
    env.reset(seed=0)
    m, d = env.sim.model, env.sim.data
    geoms = hand_geoms(m)
    r = mujoco.Renderer(m, S, S)
    r.enable_segmentation_rendering()

    def rows() -> dict[str, float]:
        out = {}
        for cam in CAMERAS:
            r.update_scene(d, camera=cam)
            seg = upright(r.render()) if env.upside_down[cam] else r.render()
            hit = np.isin(seg[..., 0], geoms) & (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)
            assert hit.sum() >= 3, f"the hand is not seen by {cam}"
            out[cam] = float(np.nonzero(hit)[0].mean())
        return out

    try:
        r.update_scene(d, camera="corner")
        seg = upright(r.render())
        floor = (seg[..., 0] == m.geom("floor").id) & (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)
        assert floor.any() and np.nonzero(floor)[0].min() >= S // 2
        z0, before = float(d.body("hand").xpos[2]), rows()
        for _ in range(15):
            env.step(np.array([0, 0, 1, 0], np.float32))
        assert float(d.body("hand").xpos[2]) > z0 + 0.08
        after = rows()
        for cam in CAMERAS:
            assert after[cam] < before[cam] - 2, (cam, before[cam], after[cam])
    finally:
        r.close()


def test_reset_seed_is_reproducible(env):
    obs5, info = env.reset(seed=5)
    vec5 = env.sim._last_rand_vec.copy()
    for _ in range(4):
        env.step(env.action_space.sample())
    again, _ = env.reset(seed=5)
    assert_same_images(again, obs5)
    same_config, info = env.reset(seed=5 + N_CONFIGS)
    assert info["config"] == 5
    assert_same_images(same_config, obs5)
    other, info = env.reset(seed=6)
    assert info["config"] == 6 and not np.array_equal(env.sim._last_rand_vec, vec5)
    assert any(not np.array_equal(other[view_name(c)], obs5[view_name(c)]) for c in CAMERAS)
    # unseeded resets continue the seeded stream: a second env draws the same configurations
    fresh = MetaworldCamerasEnv(TASK)
    try:
        assert_same_images(fresh.reset(seed=5)[0], obs5)
        env.reset(seed=5)
        assert [env.reset()[1]["config"] for _ in range(3)] == [fresh.reset()[1]["config"] for _ in range(3)]
    finally:
        fresh.close()


def test_gripper_state_closes_and_opens(env):
    obs, _ = env.reset(seed=1)
    g = [float(obs[GRIPPER_KEY][0])]
    assert env.observation_space[GRIPPER_KEY].contains(obs[GRIPPER_KEY]) and g[0] > 0.9   # open after reset
    for effort in (1.0, -1.0):
        for _ in range(10):
            obs, *_ = env.step(np.array([0, 0, 0, effort], np.float32))
            assert env.observation_space[GRIPPER_KEY].contains(obs[GRIPPER_KEY])
        g.append(float(obs[GRIPPER_KEY][0]))
    assert g[1] < g[0] - 0.2, g     # +1 closes
    assert g[2] > g[1], g           # -1 opens again


def test_env_passes_the_env_checker():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID)
    try:
        assert env.spec.max_episode_steps == MAX_EPISODE_STEPS
        check_env(env.unwrapped)
    finally:
        env.close()


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
def test_multiview_stack_passes_images_and_gripper_through():
    """config/metaworld.yaml through make_multiview_env: the Dict-of-views env goes through MultiViewObservation as
    it is, MissingViews hides one camera per step (zero image) and never the gripper; gymnasium's and SB3's
    checkers pass."""
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    scen = load_scenario(METAWORLD_YAML)
    assert [v.name for v in scen.views] == [view_name(c) for c in CAMERAS]
    assert all(v.kind == "image" and v.shape == (3, S, S) for v in scen.views)
    assert scen.action_dim == 4 and scen.max_episode_steps == MAX_EPISODE_STEPS
    assert scen.env_id.endswith(":" + ENV_ID)
    env = make_multiview_env(METAWORLD_YAML, "random_k:1", seed=0, env_kwargs={"task": "hammer"})
    try:
        assert env.unwrapped.task == "hammer-v3"
        assert list(env.observation_space.spaces) == [*(view_name(c) for c in CAMERAS), GRIPPER_KEY]
        assert env.observation_space[view_name(CAMERAS[0])] == gym.spaces.Box(0, 255, (3, S, S), np.uint8)
        check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=False)
        obs, info = env.reset(seed=3)
        for _ in range(3):
            mask = info["view_mask"]
            assert mask.sum() == len(CAMERAS) - 1
            for i, cam in enumerate(CAMERAS):
                img = obs[view_name(cam)]
                assert img.dtype == np.uint8 and (img.any() if mask[i] else not img.any()), (cam, mask)
            assert obs[GRIPPER_KEY].shape == (1,) and 0.0 <= obs[GRIPPER_KEY][0] <= 1.0
            assert env.observation_space.contains(obs)
            obs, _, _, _, info = env.step(env.action_space.sample())
    finally:
        env.close()


@pytest.mark.parametrize("paper_task", sorted(PAPER_TASKS))
def test_the_papers_tasks_construct(paper_task):
    name = task_name(paper_task)
    assert name == PAPER_TASKS[paper_task] and name in ALL_V3_ENVIRONMENTS
    env = MetaworldCamerasEnv(name, image_size=32)
    try:
        obs, info = env.reset(seed=0)
        assert info["task"] == name and env.observation_space.contains(obs)
        obs, reward, *_ = env.step(np.zeros(4, np.float32))
        assert env.observation_space.contains(obs) and np.isfinite(reward)
    finally:
        env.close()


def test_bad_arguments_fail_clearly():
    with pytest.raises(ValueError, match="unknown Metaworld task"):
        task_name("drawer-close-v2")
    with pytest.raises(ValueError, match="unknown camera"):
        MetaworldCamerasEnv(TASK, cameras=("corner", "nowhere"))

"""Metaworld with three cameras as a multi-view POMDP (paper section 5.3, appendix D.3).

One Metaworld v3 task (a Sawyer arm on a table; the paper's 8 tasks are :data:`PAPER_TASKS`) observed by three
third-person cameras of the Metaworld scene, ``corner``, ``corner2`` and ``corner3`` (:data:`CAMERAS`; any
camera of the model may be named), each rendered offscreen by ``mujoco.Renderer`` at ``image_size`` x
``image_size`` (84). Each camera is one view of ``config/metaworld.yaml``.

Observation (a ``Dict``, not a flat ``Box``: image views are not cut out of a flat vector)::

    {"cam_corner":  Box(0, 255, (3, 84, 84), uint8),     # one per camera, channels first, upright
     "cam_corner2": ..., "cam_corner3": ...,
     "gripper":     Box(0, 1, (1,), float32)}            # not a view (below)

``gripper`` is the ground-truth state of the gripper (paper D.3: it "might not be visible in any of these three
cameras", so the policy gets it concatenated to the latent state; it is NOT one of the views and
:class:`sim_bridges.multiview.MissingViews` never hides it): Metaworld's own normalised finger distance
(state observation entry 3, ``|rightclaw - leftclaw| / 0.1`` clipped to [0, 1]): about 1 open, lower when
closed (it stops above 0 when the fingers close on an object).

Orientation: the Metaworld scene defines ``corner``, ``corner2``, ``corner3`` (and ``corner4``) with their
image-up axis (the camera frame's y axis) pointing DOWN in the world (world-z component -0.96, -0.87, -0.53,
-0.87), so MuJoCo renders them upside down (the table above, the floor at the top of the picture). A camera
whose y axis points down at construction (:func:`camera_is_upside_down`) is turned the right way up by a
180-degree rotation of its image (:func:`orient`, both axes flipped: the same as rolling the camera 180 degrees
about its optical axis; a vertical flip alone would mirror the scene). ``topview`` is upright and kept as is.
The decision is made once, from the pose at construction (the cameras above are fixed in the world).

Action: Metaworld's ``Box(-1, 1, (4,), float32)`` (hand displacement x, y, z, gripper effort: +1 closes).
Reward: Metaworld's (v2 reward functions, in [0, 10]); ``info["success"]`` (bool) and Metaworld's other
``info`` entries. Nothing terminates; episodes are truncated at ``max_episode_steps`` (500, Metaworld's
``max_path_length``; through ``gym.make`` the step limit is gymnasium's ``TimeLimit``, 500 by registration).

Configurations (paper D.3: "each task has 50 randomized configurations such as initial poses of robot arms,
objects, and goals"): the 50 train tasks of Metaworld's MT1 benchmark for the task (the same goal positions as
ML1's train tasks), drawn with ``benchmark_seed`` (0). ``reset(seed=s)`` sets configuration ``s % 50`` and seeds
the env; a reset without a seed draws the configuration from the env's generator (so ``reset(seed=s)`` then
plain resets is one reproducible stream); ``reset(options={"config": k})`` picks configuration k. A reset is
deterministic: the same configuration gives the same images, byte for byte.

Rendering is offscreen on the CPU: ``MUJOCO_GL`` defaults to ``egl`` (Mesa's llvmpipe through EGL; set here,
before mujoco is imported, when the variable is unset; set ``MUJOCO_GL=osmesa`` (Debian ``libosmesa6``) or a
GPU's EGL yourself to change it; import this module before anything imports mujoco). For speed the scene is
drawn without shadows, reflections and multisampling (:data:`RENDER_FLAGS_OFF`, ``offsamples = 0``): about ten
times faster under llvmpipe than MuJoCo's defaults (``bench/bench_metaworld_render.py`` measures it).
"""
from __future__ import annotations

import os
import sys
import weakref
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")   # before mujoco is imported: offscreen, no display needed

import gymnasium as gym  # noqa: E402
import metaworld  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from gymnasium import spaces  # noqa: E402
from metaworld.env_dict import ALL_V3_ENVIRONMENTS  # noqa: E402
from mujoco import gl_context as _gl_context  # noqa: E402

__all__ = ["CAMERAS", "ENV_ID", "GRIPPER_KEY", "IMAGE_SIZE", "MAX_EPISODE_STEPS", "N_CONFIGS", "PAPER_TASKS",
           "RENDER_FLAGS_OFF", "MetaworldCamerasEnv", "benchmark_tasks", "camera_is_upside_down", "gl_backend",
           "orient", "task_name", "view_name"]

ENV_ID = "F2C/MetaworldCameras-v0"
PAPER_TASKS = {
    "close_drawer": "drawer-close-v3",
    "open_door": "door-open-v3",
    "push_wall": "push-wall-v3",
    "pick_place": "pick-place-v3",
    "peg_unplug": "peg-unplug-side-v3",
    "close_box": "box-close-v3",
    "hammer": "hammer-v3",
    "open_window": "window-open-v3",
}
"""The paper's 8 tasks (section 5.3, following Chen et al. 2021) -> Metaworld v3 env names."""
CAMERAS = ("corner", "corner2", "corner3")
"""The default three third-person cameras (views ``cam_corner``, ``cam_corner2``, ``cam_corner3``)."""
IMAGE_SIZE = 84
MAX_EPISODE_STEPS = 500
"""Metaworld's ``max_path_length``."""
N_CONFIGS = 50
"""Randomised configurations per task (Metaworld's ``_N_GOALS``)."""
GRIPPER_KEY = "gripper"
RENDER_FLAGS_OFF = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION)
"""Scene render flags switched off (with ``model.vis.quality.offsamples = 0``, no multisampling)."""
_NO_LIMIT = sys.maxsize


def gl_backend() -> str:
    """The OpenGL platform mujoco renders with (``egl``, ``osmesa``, ``glfw``, ...; ``none`` when disabled): fixed
    by ``MUJOCO_GL`` when mujoco was first imported in this process."""
    ctx = getattr(_gl_context, "GLContext", None)
    return "none" if ctx is None else ctx.__module__.rsplit(".", 1)[-1]


def view_name(camera: str) -> str:
    """The observation key (and view name) of a camera: ``cam_<camera>``."""
    return f"cam_{camera}"


def task_name(task: str) -> str:
    """A Metaworld v3 env name (``drawer-close-v3``) or a key of :data:`PAPER_TASKS` (``close_drawer``) -> the v3
    env name; ValueError for anything else."""
    name = PAPER_TASKS.get(task, task)
    if name not in ALL_V3_ENVIRONMENTS:
        raise ValueError(f"unknown Metaworld task {task!r}: give a v3 env name (e.g. 'drawer-close-v3') or one of "
                         f"the paper's tasks {sorted(PAPER_TASKS)}")
    return name


@lru_cache(maxsize=32)
def benchmark_tasks(task: str, benchmark_seed: int = 0) -> tuple[Any, ...]:
    """The task's 50 randomised configurations: Metaworld's MT1 train tasks drawn with ``benchmark_seed``."""
    return tuple(metaworld.MT1(task_name(task), seed=int(benchmark_seed)).train_tasks)


def camera_is_upside_down(model: mujoco.MjModel, data: mujoco.MjData, camera: str) -> bool:
    """True when the camera's image-up axis (its frame's y axis, ``data.cam_xmat``) points down in the world."""
    up = data.cam_xmat[model.camera(camera).id].reshape(3, 3)[:, 1]
    return bool(up[2] < 0.0)


def orient(image: np.ndarray, upside_down: bool) -> np.ndarray:
    """A rendered ``[H, W, 3]`` image -> the view ``[3, H, W]`` uint8, rotated 180 degrees if ``upside_down``."""
    if upside_down:
        image = image[::-1, ::-1]
    return np.ascontiguousarray(image.transpose(2, 0, 1))


class MetaworldCamerasEnv(gym.Env):
    """A Metaworld v3 task seen by cameras (module docstring): ``Dict`` of ``[3, S, S]`` uint8 camera images plus
    the gripper state, Metaworld's 4-d action and reward. Registered as ``F2C/MetaworldCameras-v0``.

    task: v3 env name or paper task (:func:`task_name`). cameras: camera names of the Metaworld model.
    image_size: S. max_episode_steps: the env's own step limit (None: none; ``gym.make`` passes None and adds
    a ``TimeLimit``, 500 unless ``max_episode_steps`` is given to ``gym.make``). benchmark_seed: draws the 50
    configurations. render_mode: None or ``"rgb_array"`` (the cameras' upright images side by side).
    Attributes: ``sim`` (the Metaworld env: ``.model``, ``.data``), ``upside_down`` (camera -> rotated?),
    ``config`` (the current configuration index).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 80}

    def __init__(self, task: str = "drawer-close-v3", cameras: Sequence[str] = CAMERAS, image_size: int = IMAGE_SIZE,
                 max_episode_steps: int | None = MAX_EPISODE_STEPS, benchmark_seed: int = 0,
                 render_mode: str | None = None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.task = task_name(task)
        self.cameras = tuple(cameras)
        if not self.cameras or len(set(self.cameras)) != len(self.cameras):
            raise ValueError(f"cameras must be distinct camera names, got {list(self.cameras)}")
        self.image_size = int(image_size)
        if self.image_size <= 0:
            raise ValueError(f"image_size must be positive, got {image_size}")
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.benchmark_seed = int(benchmark_seed)
        self._tasks = benchmark_tasks(self.task, self.benchmark_seed)
        self._renderer: mujoco.Renderer | None = None
        self.sim: Any = ALL_V3_ENVIRONMENTS[self.task]()
        self.sim.max_path_length = self.max_episode_steps or _NO_LIMIT
        self.sim.set_task(self._tasks[0])
        model, data = self.sim.model, self.sim.data
        known = [model.camera(i).name for i in range(model.ncam)]
        unknown = [c for c in self.cameras if c not in known]
        if unknown:
            raise ValueError(f"unknown camera(s) {unknown}; the Metaworld model has {known}")
        backend = gl_backend()
        if backend == "none" or (backend == "glfw" and not os.environ.get("DISPLAY")):
            raise RuntimeError(f"mujoco renders with {backend!r} (chosen by MUJOCO_GL when mujoco was first "
                               "imported), which cannot render offscreen here: set MUJOCO_GL=egl (or osmesa) in the "
                               "environment, or import sim_bridges.metaworld.env before mujoco")
        mujoco.mj_forward(model, data)
        self.upside_down = {c: camera_is_upside_down(model, data, c) for c in self.cameras}
        model.vis.quality.offsamples = 0
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.image_size)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.image_size)
        self._renderer = mujoco.Renderer(model, self.image_size, self.image_size)
        for flag in RENDER_FLAGS_OFF:
            self._renderer.scene.flags[flag] = 0
        # free the GL context before the interpreter tears mujoco's GL bindings down
        self._finalizer = weakref.finalize(self, self._renderer.close)
        image = spaces.Box(0, 255, (3, self.image_size, self.image_size), np.uint8)
        self.observation_space = spaces.Dict([*((view_name(c), image) for c in self.cameras),
                                              (GRIPPER_KEY, spaces.Box(0.0, 1.0, (1,), np.float32))])
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.config: int | None = None
        self._last: dict[str, np.ndarray] | None = None

    def _observation(self, state: np.ndarray) -> dict[str, np.ndarray]:
        if self._renderer is None:
            raise RuntimeError("the env is closed")
        obs: dict[str, np.ndarray] = {}
        for cam in self.cameras:
            self._renderer.update_scene(self.sim.data, camera=cam)
            obs[view_name(cam)] = orient(self._renderer.render(), self.upside_down[cam])
        obs[GRIPPER_KEY] = np.clip(np.asarray(state[3:4], dtype=np.float32), 0.0, 1.0)
        self._last = obs
        return obs

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if options and "config" in options:
            config = int(options["config"])
            if not 0 <= config < len(self._tasks):
                raise ValueError(f"options['config'] must lie in [0, {len(self._tasks)}), got {config}")
        elif seed is not None:
            config = int(seed) % len(self._tasks)
        else:
            config = int(self.np_random.integers(len(self._tasks)))
        self.config = config
        self.sim.set_task(self._tasks[config])
        state, _ = self.sim.reset()
        return self._observation(state), {"config": config, "task": self.task}

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self.config is None:
            raise RuntimeError("step() before reset()")
        a = np.clip(np.asarray(action, dtype=np.float32).reshape(4), -1.0, 1.0)
        state, reward, _, truncated, info = self.sim.step(a)
        info = dict(info)
        info["success"] = bool(info.get("success", False))
        return self._observation(state), float(reward), False, bool(truncated), info

    def render(self) -> np.ndarray | None:
        """``rgb_array``: the cameras' upright images of the last observation side by side, ``[S, n S, 3]``."""
        if self.render_mode != "rgb_array" or self._last is None:
            return None
        return np.concatenate([self._last[view_name(c)].transpose(1, 2, 0) for c in self.cameras], axis=1)

    def close(self) -> None:
        if self._renderer is not None:
            self._finalizer()
            self._renderer = None
        if getattr(self, "sim", None) is not None:
            self.sim.close()
            self.sim = None


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=MetaworldCamerasEnv, max_episode_steps=MAX_EPISODE_STEPS,
                 kwargs={"max_episode_steps": None}, disable_env_checker=True)

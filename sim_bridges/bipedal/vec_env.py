"""N multi-view simulators in one SB3 ``VecEnv``, views masked and represented in one batch: the policy stage's
fast path (paper 5.1, D.1 step 3: PPO on a frozen representation with missing views).

Today's path for N envs is SB3's ``DummyVecEnv`` over N wrapper stacks (``gym.make`` -> MultiViewObservation ->
MissingViews -> representation -> Monitor, :func:`sim_bridges.bipedal.env.make_bipedal_env`): per env and
step, four Python wrappers, dict observations, and one belief step at batch 1. :class:`MultiViewVecEnv` gives
the SAME observations, rewards, dones, masks and infos for the same seeds and actions (tests/test_vec_env.py),
with per step only the N simulator calls in a Python loop; the view split, the masks' fill values and the
representation run once for all N envs:

==========================  ===================================================================
representation              observation (one row per env)
==========================  ===================================================================
``vanilla`` (Vanilla-RL)    the views in spec order, missing views mean-imputed (MeanImputationFlatten)
F2C / SLAC / MVTCAE         the belief mean of Eq. 11 (optionally [mean, logvar]), by
                            :class:`f2c_core.batch_filter.BatchBeliefFilter` (BeliefObservation)
CMC                         the average embedding of the available views (CMCObservation)
==========================  ===================================================================

Semantics copied from the stack it replaces: each env's masks come from its own
:class:`~f2c_core.missing.MaskStream` (seeded like MissingViews: ``mask_seeds[i]``, reseeded by the
``reset`` seeds); a finished episode's last observation goes to ``info["terminal_observation"]`` and the env
is reset at once (DummyVecEnv); ``info["episode"]`` carries the return, length and time the way SB3's
``Monitor`` writes it, so ``env_is_wrapped(Monitor)`` is True; ``info["view_mask"]`` is the step's mask;
rewards are float32. The action fed to the prior is the action clipped to the action space (as the
simulator applies it). ``timings`` accumulates the seconds spent in the simulators and in the
representation (the bench's profile breakdown).
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from f2c_core.missing import MaskStream, MissingPattern, parse_pattern
from f2c_core.views import ViewSpec

from .env import DEFAULT_SCENARIO, check_fill, load_fill, load_scenario, view_spaces

__all__ = ["BatchRepresentation", "MultiViewVecEnv", "make_multiview_vec_env"]


# ---------------------------------------------------------------------------------------------- representations
class BatchRepresentation:
    """What the policy observes, for a batch of envs: ``__call__(prev_action [n, A], vec [n, V, d_max],
    mask [n, V] bool, rows [n], first) -> obs [n, F]``. ``vec`` holds the raw padded views with missing views
    already replaced by their fill value; ``first`` = these rows start an episode; ``rows`` = which envs."""

    observation_space: spaces.Box

    def __call__(self, prev_action: np.ndarray, vec: np.ndarray, mask: np.ndarray, rows: np.ndarray,
                 first: bool) -> np.ndarray:
        raise NotImplementedError


class MeanImputation(BatchRepresentation):
    """Vanilla-RL (paper D.1): the views concatenated in spec order (fill values of missing views already in)."""

    def __init__(self, views: Sequence[ViewSpec], d_max: int, space: spaces.Dict):
        self._take = np.array([i * d_max + j for i, v in enumerate(views) for j in range(v.size)])
        low = np.concatenate([space[v.name].low.reshape(-1) for v in views]).astype(np.float32)
        high = np.concatenate([space[v.name].high.reshape(-1) for v in views]).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)

    def __call__(self, prev_action: np.ndarray, vec: np.ndarray, mask: np.ndarray, rows: np.ndarray,
                 first: bool) -> np.ndarray:
        return vec.reshape(len(vec), -1)[:, self._take]


class BatchBelief(BatchRepresentation):
    """The frozen MV-SSM's belief (Eq. 11) per env, as :class:`~sim_bridges.bipedal.env.BeliefObservation`."""

    def __init__(self, model: Any, n_envs: int, use_variance: bool, action_dim: int):
        from f2c_core.batch_filter import BatchBeliefFilter

        if model.action_dim != action_dim:
            raise ValueError(f"model action_dim {model.action_dim} != env action size {action_dim}")

        self.filter = BatchBeliefFilter.from_model(model, n_envs)
        self.use_variance = bool(use_variance)
        D = model.cfg.latent_dim
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2 * D if use_variance else D,), dtype=np.float32)

    def __call__(self, prev_action: np.ndarray, vec: np.ndarray, mask: np.ndarray, rows: np.ndarray,
                 first: bool) -> np.ndarray:
        if first:
            self.filter.reset(rows)
        mean, logvar = self.filter.step(prev_action, vec, mask, rows=rows)
        return np.concatenate([mean, logvar], 1) if self.use_variance else mean


class BatchCMC(BatchRepresentation):
    """CMC's average embedding of the available views, as :class:`~sim_bridges.bipedal.env.CMCObservation`."""

    def __init__(self, model: Any):
        self.model = model.eval()
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(model.cfg.latent_dim,), dtype=np.float32)

    def __call__(self, prev_action: np.ndarray, vec: np.ndarray, mask: np.ndarray, rows: np.ndarray,
                 first: bool) -> np.ndarray:
        import torch

        with torch.inference_mode():
            z = self.model.represent(torch.from_numpy(np.ascontiguousarray(vec)), (), torch.from_numpy(mask))
        return z.numpy().astype(np.float32)


def representation_for(representation: str | Path, views: Sequence[ViewSpec], n_envs: int, d_max: int,
                       space: spaces.Dict, use_variance: bool, action_dim: int) -> BatchRepresentation:
    """``vanilla`` or a checkpoint path (F2C/SLAC/MVTCAE -> belief, CMC -> embedding), as make_bipedal_env."""
    if str(representation) == "vanilla":
        return MeanImputation(views, d_max, space)
    path = Path(representation)
    if not path.exists():
        raise FileNotFoundError(f"representation must be 'vanilla' or a checkpoint path; {str(representation)!r} "
                                "is none")
    from f2c_core.checkpoint import load_model
    from f2c_core.cmc import CMC

    model, _ = load_model(path, expected_views=list(views), what="environment")
    if isinstance(model, CMC):
        return BatchCMC(model)
    return BatchBelief(model, n_envs, use_variance, action_dim)


# ---------------------------------------------------------------------------------------------- the VecEnv
class MultiViewVecEnv(VecEnv):
    """``len(envs)`` flat-observation simulators with views, missing views and one batched representation.

    envs: gymnasium envs with a flat ``Box`` observation (``gym.make``, step limit included). views: the
    scenario's views (``indices`` into that observation). masks: one :class:`MaskStream` per env.
    fill: per-view fill values of missing views. representation: a :class:`BatchRepresentation`.
    """

    def __init__(self, envs: Sequence[gym.Env], views: Sequence[ViewSpec], masks: Sequence[MaskStream],
                 fill: Mapping[str, np.ndarray], representation: BatchRepresentation):
        if not envs or len(masks) != len(envs):
            raise ValueError(f"need one mask stream per env, got {len(masks)} for {len(envs)} envs")
        self.envs, self.views, self.masks, self.rep = list(envs), list(views), list(masks), representation
        src = self.envs[0].observation_space
        self.view_space = view_spaces(src, self.views)
        check_fill(dict(fill), self.view_space)
        act = self.envs[0].action_space
        if not isinstance(act, spaces.Box):
            raise TypeError(f"MultiViewVecEnv needs a Box action space, got {act}")
        super().__init__(len(self.envs), representation.observation_space, act)
        N, V, n_obs = len(self.envs), len(self.views), src.shape[0]
        self.d_max = max(v.size for v in self.views)
        # flat observation (+ one zero column) -> padded views [V, d_max]; padding reads the zero column
        self._gather = np.full((V, self.d_max), n_obs)
        self._fill = np.zeros((V, self.d_max), np.float32)
        for i, v in enumerate(self.views):
            self._gather[i, :v.size] = v.indices
            self._fill[i, :v.size] = np.asarray(fill[v.name], np.float32).reshape(-1)
        self._flat = np.zeros((N, n_obs + 1), np.float32)
        self._mask = np.ones((N, V), bool)
        self._low, self._high = act.low.astype(np.float32), act.high.astype(np.float32)
        self._zero_action = np.zeros((N, *act.shape), np.float32)
        self._actions = self._zero_action
        self._ep_return = np.zeros(N)
        self._ep_len = np.zeros(N, int)
        self._t_start = time.time()                  # Monitor's "t": seconds since the env was made
        self._all = np.arange(N)
        self.reset_infos: list[dict[str, Any]] = [{} for _ in range(N)]
        self.timings = {"env": 0.0, "representation": 0.0}

    # ------------------------------------------------------------------ helpers
    def _views(self, rows: np.ndarray) -> np.ndarray:
        """Raw padded views [n, V, d_max] of ``rows``, missing views replaced by their fill values."""
        vec = self._flat[rows][:, self._gather]
        return np.where(self._mask[rows, :, None], vec, self._fill)

    def _represent(self, prev_action: np.ndarray, rows: np.ndarray, first: bool) -> np.ndarray:
        t = time.perf_counter()
        out = self.rep(prev_action, self._views(rows), self._mask[rows], rows, first)
        self.timings["representation"] += time.perf_counter() - t
        return np.asarray(out, np.float32)

    def _reset_env(self, i: int, seed: int | None, options: dict | None) -> dict[str, Any]:
        kwargs = {"options": options} if options else {}
        obs, info = self.envs[i].reset(seed=seed, **kwargs)
        self._flat[i, :-1] = obs
        mask = self.masks[i].reset(seed)
        self._mask[i] = mask
        self._ep_return[i], self._ep_len[i] = 0.0, 0
        return {**info, "view_mask": mask.copy()}

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        for i in range(self.num_envs):
            self.reset_infos[i] = self._reset_env(i, self._seeds[i], self._options[i])
        self._reset_seeds()
        self._reset_options()
        return self._represent(self._zero_action, self._all, True)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        N = self.num_envs
        rews = np.zeros(N, np.float32)
        dones = np.zeros(N, bool)
        infos: list[dict[str, Any]] = []
        t = time.perf_counter()
        for i, env in enumerate(self.envs):
            obs, r, terminated, truncated, info = env.step(self._actions[i])
            self._flat[i, :-1] = obs
            self._mask[i] = self.masks[i].advance()
            rews[i] = r
            dones[i] = terminated or truncated
            infos.append({**info, "view_mask": self._mask[i].copy(),
                          "TimeLimit.truncated": truncated and not terminated})
            self._ep_return[i] += float(r)
            self._ep_len[i] += 1
        self.timings["env"] += time.perf_counter() - t
        prev = np.clip(np.asarray(self._actions, np.float32).reshape(self._zero_action.shape), self._low, self._high)
        obs_out = self._represent(prev, self._all, False)
        done = np.flatnonzero(dones)
        if len(done):
            t = time.perf_counter()
            for i in done:
                infos[i]["terminal_observation"] = obs_out[i].copy()
                infos[i]["episode"] = {"r": round(float(self._ep_return[i]), 6), "l": int(self._ep_len[i]),
                                       "t": round(time.time() - self._t_start, 6)}
                self.reset_infos[i] = self._reset_env(i, None, None)
            self.timings["env"] += time.perf_counter() - t
            obs_out[done] = self._represent(self._zero_action[done], done, True)
        return obs_out, rews, dones, infos

    def close(self) -> None:
        for env in self.envs:
            env.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [self.envs[i].get_wrapper_attr(attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for i in self._get_indices(indices):
            setattr(self.envs[i], attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        return [self.envs[i].get_wrapper_attr(method_name)(*method_args, **method_kwargs)
                for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """True for SB3's ``Monitor`` (its episode statistics are written here); else the envs' own wrappers."""
        from stable_baselines3.common.env_util import is_wrapped
        from stable_baselines3.common.monitor import Monitor

        return [issubclass(Monitor, wrapper_class) or is_wrapped(self.envs[i], wrapper_class)
                for i in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [env.render() for env in self.envs]


# ---------------------------------------------------------------------------------------------- factory
def make_multiview_vec_env(views_yaml: str | Path = DEFAULT_SCENARIO, pattern: str | MissingPattern = "none",
                           seeds: Sequence[int] = (0,), representation: str | Path = "vanilla",
                           fill: Mapping[str, Any] | str | Path | None = None, *, use_variance: bool = False,
                           max_episode_steps: int | None = None,
                           make_env: Callable[..., gym.Env] | None = None) -> MultiViewVecEnv:
    """The fast equivalent of ``DummyVecEnv([Monitor(make_bipedal_env(views_yaml, pattern, seed=s,
    representation=..., fill=..., use_variance=..., max_episode_steps=...)) for s in seeds])``: one env per
    mask seed ``s`` (as make_bipedal_env's ``seed``). ``make_env(env_id, **kwargs)`` builds a simulator
    (default ``gym.make``)."""
    scen = load_scenario(views_yaml)
    kwargs: dict[str, Any] = {}
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = int(max_episode_steps)
    make = make_env or gym.make
    envs = [make(scen.env_id, **kwargs) for _ in seeds]
    if envs[0].action_space.shape != (scen.action_dim,):
        raise ValueError(f"{scen.env_id} has actions {envs[0].action_space.shape}, scenario says {scen.action_dim}")
    names = [v.name for v in scen.views]
    pat = parse_pattern(pattern, names) if isinstance(pattern, str) else pattern
    spec = envs[0].spec
    horizon = int(spec.max_episode_steps) if spec is not None and spec.max_episode_steps else (
        scen.max_episode_steps or 1600)
    masks = [MaskStream(pat, len(scen.views), horizon, int(s)) for s in seeds]
    space = view_spaces(envs[0].observation_space, scen.views)
    d_max = max(v.size for v in scen.views)
    rep = representation_for(representation, scen.views, len(envs), d_max, space, use_variance, scen.action_dim)
    return MultiViewVecEnv(envs, scen.views, masks, load_fill(fill, scen.views), rep)

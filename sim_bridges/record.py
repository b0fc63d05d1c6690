"""In-process recording of a policy's episodes as :class:`f2c_core.dataset.Trajectories` (no ROS).

:func:`record_policy_episodes` runs a policy on the multi-view env of :func:`sim_bridges.multiview.make_multiview_env`
(a scenario YAML, a missing-view pattern, a representation: the raw views, Vanilla-RL's flat vector or a
checkpoint's belief) and stores what pretraining reads, in the layout of :mod:`f2c_core.dataset`: per step t of
each episode,

* ``obs[view][t]``: the RAW views o_t as the representation got them: the Dict observation of the
  ``MultiViewObservation -> MissingViews`` stack (float32; an image view uint8 ``[C, H, W]``, as
  :mod:`f2c_core.dataset` stores images), so a missing view holds its fill value (zeros by default), never its
  true value;
* ``masks[t]``: the pattern's availability row (``info["view_mask"]``);
* ``actions[t]``: a_t, the policy's answer to the representation of o_t, as the model sees it
  (:class:`f2c_core.actions.ActionEncoding`: a Box action clipped, a multi-discrete action's one-hots);
* ``rewards[t]``: the reward of ``env.step(a_t)`` (float32); ``episode_starts[t]``: t is the reset observation;
  ``dones[t]``: that step terminated or truncated the episode. The final observation is not a row (nothing
  acted on it).

This is the row convention of the recorded bags (:mod:`f2c_ros.bags.bag_dataset`: row t pairs o_t with the action
stamped with tick t and the reward published at tick t+1; the terminal tick is not a row), so a ROS graph run
recorded with ``f2c launch --record`` and this function give the same arrays for the same simulator seeds, pattern
and deterministic policy. Episode k of the ROS simulator node is reset with ``seed + k``
(:class:`sim_bridges.gym_sim.GymSim`); :func:`sim_episode_seeds` lists those seeds.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from f2c_core.actions import ActionEncoding
from f2c_core.dataset import Trajectories
from f2c_core.missing import MissingPattern

__all__ = ["record_policy_episodes", "sim_episode_seeds"]


def _dtype(view: Any) -> Any:
    """How a view's observations are stored: uint8 for an image view (pixel levels), float32 otherwise."""
    return np.uint8 if view.kind == "image" else np.float32


def sim_episode_seeds(seed: int, episodes: int) -> list[int]:
    """The reset seeds of the ROS simulator node's first ``episodes`` episodes: episode k is reset with ``seed + k``."""
    return [int(seed) + k for k in range(int(episodes))]


class _ViewTap(gym.Wrapper):
    """Passes everything through and keeps the latest Dict observation of the views (copies) below the
    representation wrapper."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.last: dict[str, np.ndarray] = {}

    def _keep(self, obs: Mapping[str, np.ndarray]) -> None:
        self.last = {k: np.array(v, np.uint8 if np.asarray(v).dtype == np.uint8 else np.float32)
                     for k, v in obs.items()}

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._keep(obs)
        return obs, info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._keep(obs)
        return obs, reward, terminated, truncated, info


def record_policy_episodes(views_yaml: str | Path, policy_fn: Callable[[Any], Any], seeds: Sequence[int],
                           pattern: str | MissingPattern = "none", *, representation: str | Path | None = None,
                           fill: Mapping[str, Any] | str | Path | None = None, use_variance: bool = False,
                           max_episode_steps: int | None = None,
                           env_kwargs: Mapping[str, Any] | None = None) -> Trajectories:
    """Run one episode per seed with ``policy_fn`` and return them as :class:`Trajectories` (module docstring).

    Args:
        views_yaml: Scenario YAML (``config/sumo.yaml``, ``config/bipedal.yaml``).
        policy_fn: ``observation -> action``: the observation is the representation's (the belief mean for a
            checkpoint), the action what ``env.step`` takes (a deterministic policy gives reproducible data).
        seeds: Reset seed of each episode, in order (one env: ``reset(seed=s)`` reseeds the simulator and the
            mask stream); :func:`sim_episode_seeds` gives the ROS simulator's.
        pattern: Missing-view pattern (:mod:`f2c_core.missing`).
        representation, fill, use_variance, max_episode_steps, env_kwargs: As for
            :func:`sim_bridges.multiview.make_multiview_env` (``env_kwargs``: the simulator's constructor
            arguments, e.g. Metaworld's ``{"task": "hammer-v3"}``, as the ROS simulator node's parameters pass them).
    """
    from sim_bridges.multiview import make_multiview_env, wrap_representation

    seeds = [int(s) for s in seeds]
    raw = make_multiview_env(views_yaml, pattern, seeds[0] if seeds else 0, None, fill,
                             max_episode_steps=max_episode_steps, env_kwargs=env_kwargs)
    views = list(raw.get_wrapper_attr("views"))
    tap = _ViewTap(raw)
    env = wrap_representation(tap, representation, use_variance=use_variance)
    enc = ActionEncoding.from_space(env.action_space)
    obs_l: dict[str, list[np.ndarray]] = {v.name: [] for v in views}
    act_l: list[np.ndarray] = []
    rew_l: list[float] = []
    start_l: list[bool] = []
    done_l: list[bool] = []
    mask_l: list[np.ndarray] = []
    try:
        for s in seeds:
            obs, info = env.reset(seed=s)
            first, done = True, False
            while not done:
                action = policy_fn(obs)
                for v in views:
                    obs_l[v.name].append(tap.last[v.name])
                mask_l.append(np.asarray(info.get("view_mask", np.ones(len(views), bool)), bool).copy())
                act_l.append(enc.encode(action))
                start_l.append(first)
                obs, reward, terminated, truncated, info = env.step(action)
                done = bool(terminated or truncated)
                rew_l.append(float(reward))
                done_l.append(done)
                first = False
    finally:
        env.close()

    def stack(xs: list[np.ndarray], shape: tuple[int, ...], dtype: Any) -> np.ndarray:
        return np.stack(xs).astype(dtype) if xs else np.zeros((0, *shape), dtype)

    return Trajectories(views, {v.name: stack(obs_l[v.name], v.shape, _dtype(v)) for v in views},
                        stack(act_l, (enc.dim,), np.float32), np.asarray(rew_l, np.float32),
                        np.asarray(start_l, bool), np.asarray(done_l, bool), stack(mask_l, (len(views),), bool))

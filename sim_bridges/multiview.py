"""Any simulator with a flat observation as a multi-view POMDP (paper section 3): gymnasium wrappers.

A scenario YAML (``config/bipedal.yaml``, ``config/sumo.yaml``) names the simulator's gymnasium id and cuts its
flat observation into views (each view's ``indices``); views go missing by an :mod:`f2c_core.missing`
pattern, and the policy sees one of the representations the paper compares:

==========================  ===================================================================
representation              wrapper stack (innermost first)
==========================  ===================================================================
``raw`` (default)           ``gym.make`` -> :class:`MultiViewObservation` -> :class:`MissingViews`
                            (Dict observation, missing views replaced by their fill value)
``vanilla`` (Vanilla-RL)    ... -> :class:`MeanImputationFlatten` (flat vector, missing views
                            mean-imputed with the train means, paper D.1/D.2 "Vanilla-RL")
checkpoint of F2C/SLAC/     ... -> :class:`BeliefObservation` (the frozen MV-SSM's belief mean
MVTCAE                      of Eq. 11, optionally with its log-variance)
checkpoint of CMC           ... -> :class:`CMCObservation` (average of the available views' embeddings)
==========================  ===================================================================

:func:`make_multiview_env` builds these stacks (:func:`sim_bridges.bipedal.env.make_bipedal_env` is the
BipedalWalker default). Wrapper order matters: :class:`MissingViews` must sit directly on a Dict-of-views env
(:class:`MultiViewObservation`), and the representation wrappers must sit above :class:`MissingViews`: they
read the step's availability mask from ``info["view_mask"]``, which :class:`MissingViews` writes at every
``reset`` and ``step`` (no ``MissingViews`` below = all views present). The representation wrappers feed the
model a_{t-1} encoded by :class:`f2c_core.actions.ActionEncoding` (a Box action clipped, a multi-discrete
action as one-hots).

Binary views (the Bipedal leg contacts) are ``Box(0, 1, float32)``, not ``MultiBinary``: a missing contact
view is replaced by its train mean (e.g. 0.4), which is no valid ``MultiBinary`` value, and SB3's
``MultiInputPolicy`` casts ``MultiBinary`` to float anyway. Every stack passes
``gymnasium.utils.env_checker.check_env`` and SB3's ``check_env`` (rewards are returned as Python floats:
the bare BipedalWalker's ``numpy.float32`` reward fails SB3's checker).

A simulator whose observation is already a ``Dict`` holding every view (Metaworld's cameras,
:mod:`sim_bridges.metaworld.env`: image views cannot be cut out of a flat vector) goes through
:class:`MultiViewObservation` as it is: its views keep the simulator's spaces (image views ``[C, H, W]`` uint8)
and its other keys (Metaworld's ``gripper`` state) pass through every wrapper up to the representation
untouched, as extras: :class:`MissingViews` never hides them. Such views need no ``indices``.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from f2c_core.actions import ActionEncoding
from f2c_core.dataset import Trajectories
from f2c_core.missing import MaskStream, MissingPattern, draw_masks, episode_mask, parse_pattern
from f2c_core.views import ViewsFile, ViewSpec, ViewSpecError, check_compatible, load_views_file

__all__ = [
    "ScenarioFile",
    "BeliefObservation",
    "CMCObservation",
    "MaskStream",
    "MeanImputationFlatten",
    "MissingViews",
    "MultiViewObservation",
    "draw_masks",
    "episode_mask",
    "load_fill",
    "load_scenario",
    "make_multiview_env",
    "check_action_space",
    "check_fill",
    "split_views",
    "view_means",
    "view_spaces",
    "wrap_representation",
]

# ---------------------------------------------------------------------------------------------- scenario
ScenarioFile = ViewsFile
"""A scenario YAML (``config/bipedal.yaml``, ``config/sumo.yaml``): simulator id, action, step limit, views."""


def load_scenario(path: str | Path) -> ScenarioFile:
    """Read a scenario YAML (:func:`f2c_core.views.load_views_file`); every vector view must name the ``indices``
    of the flat observation it takes (image views come from a Dict-of-views simulator and have none)."""
    scen = load_views_file(path)
    for v in scen.views:
        if v.is_vector and not v.indices:
            raise ViewSpecError(f"{path}: view {v.name!r} has no `indices` into the flat observation")
    return scen


def _views_of(views: str | Path | Sequence[ViewSpec]) -> list[ViewSpec]:
    if isinstance(views, (str, Path)):
        return load_scenario(views).views
    return list(views)


def split_views(obs: np.ndarray, views: Sequence[ViewSpec]) -> dict[str, np.ndarray]:
    """Flat observation(s) [..., N] -> {view name: obs[..., view.indices]} as float32 (spec order)."""
    obs = np.asarray(obs, dtype=np.float32)
    return {v.name: obs[..., list(v.indices)] for v in views}


def view_means(traj: Trajectories, episodes: Sequence[int] | None = None) -> dict[str, np.ndarray]:
    """Per-view mean over the OBSERVED steps of ``traj`` (optionally only the given episodes): the fill
    values of Vanilla-RL's mean imputation (paper D.1: "mean values of the train data")."""
    if episodes is not None:
        traj = traj.select_episodes(episodes)
    out: dict[str, np.ndarray] = {}
    for i, v in enumerate(traj.views):
        x = traj.obs[v.name][traj.masks[:, i]]
        out[v.name] = (x.mean(0) if len(x) else np.zeros(v.shape)).astype(np.float32)
    return out


def load_fill(fill: Mapping[str, Any] | str | Path | None, views: Sequence[ViewSpec]) -> dict[str, np.ndarray]:
    """Fill values for every view: a mapping name -> values, a ``Trajectories`` ``.npz`` (its per-view means;
    pass the TRAIN split's file), or None (zeros). Views the mapping lacks are zero-filled."""
    if isinstance(fill, (str, Path)):
        fill = view_means(Trajectories.load(fill))
    fill = dict(fill or {})
    unknown = set(fill) - {v.name for v in views}
    if unknown:
        raise ValueError(f"fill values given for unknown view(s) {sorted(unknown)}; views: {[v.name for v in views]}")
    out: dict[str, np.ndarray] = {}
    for v in views:
        x = np.asarray(fill.get(v.name, np.zeros(v.shape)), dtype=np.float32)
        if x.shape != v.shape:
            raise ValueError(f"fill value of view {v.name!r} has shape {x.shape}, expected {v.shape}")
        out[v.name] = x
    return out


def view_spaces(src: spaces.Space, views: Sequence[ViewSpec]) -> spaces.Dict:
    """The Dict observation space {view name: Box} of a flat ``Box`` observation split by each view's ``indices``
    (spec order kept): real views keep the simulator's bounds at their indices, binary views are
    ``Box(0, 1, float32)`` (see the module docstring for why not ``MultiBinary``)."""
    if not isinstance(src, spaces.Box) or len(src.shape) != 1:
        raise TypeError(f"views are cut out of a flat Box observation, got {src}")
    n = src.shape[0]
    parts = []
    for v in views:
        if v.kind == "image":
            raise ViewSpecError(f"view {v.name!r}: image views cannot be cut out of a flat observation")
        if not v.indices or min(v.indices) < 0 or max(v.indices) >= n:
            raise ViewSpecError(f"view {v.name!r}: indices {list(v.indices)} must lie in [0, {n})")
        idx = list(v.indices)
        if v.kind == "binary":
            box = spaces.Box(0.0, 1.0, shape=v.shape, dtype=np.float32)
        else:
            box = spaces.Box(src.low[idx].astype(np.float32), src.high[idx].astype(np.float32), dtype=np.float32)
        parts.append((v.name, box))
    return spaces.Dict(parts)  # a sequence keeps the spec order


def holds_views(src: spaces.Space, views: Sequence[ViewSpec]) -> bool:
    """Whether ``src`` is a Dict observation holding every view by name (a Dict-of-views simulator)."""
    return isinstance(src, spaces.Dict) and all(v.name in src.spaces for v in views)


def dict_view_spaces(src: spaces.Dict, views: Sequence[ViewSpec]) -> spaces.Dict:
    """The observation space of a Dict-of-views simulator as :class:`MultiViewObservation` passes it on: the
    views' own spaces in spec order, then the other keys (extras) in the simulator's order. Each view must be a
    ``Box`` of the spec's shape (image views ``[C, H, W]``, vector views ``[size]``)."""
    for v in views:
        box = src.spaces[v.name]
        if not isinstance(box, spaces.Box) or tuple(box.shape) != tuple(v.shape):
            raise ViewSpecError(f"view {v.name!r} ({v.kind}, shape {list(v.shape)}): the simulator's observation "
                                f"space there is {box}")
    names = {v.name for v in views}
    return spaces.Dict([*((v.name, src.spaces[v.name]) for v in views),
                        *((k, s) for k, s in src.spaces.items() if k not in names)])


def check_action_space(space: spaces.Space, scen: ScenarioFile) -> None:
    """Raise ValueError when the simulator's action space is not the scenario's (``action_dim``, ``action_nvec``)."""
    enc = ActionEncoding.from_space(space)
    if enc.dim != scen.action_dim or enc.nvec != scen.action_nvec:
        want = f"MultiDiscrete({list(scen.action_nvec)})" if scen.action_nvec else f"Box({scen.action_dim})"
        raise ValueError(f"{scen.env_id} has actions {space}, the scenario says {want}")


def check_fill(fill: Mapping[str, np.ndarray], space: spaces.Dict) -> None:
    """Raise ValueError when a view's fill value lies outside that view's observation space (keys of ``space``
    without a fill value, the extras of a Dict-of-views simulator, are not checked)."""
    for name, box in space.spaces.items():
        if name in fill and isinstance(box, spaces.Box) and not box.contains(fill[name]):
            raise ValueError(f"fill value of view {name!r} {fill[name].tolist()} lies outside its "
                             f"observation space [{box.low.tolist()}, {box.high.tolist()}]")


# ---------------------------------------------------------------------------------------------- wrappers
class MultiViewObservation(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Flat observation -> Dict {view name: Box} by each view's ``indices`` (spec order kept in the Dict).

    Real views keep the simulator's bounds at their indices; binary views are ``Box(0, 1, float32)``
    (see the module docstring for why not ``MultiBinary``). Attribute ``views`` holds the specs.

    A simulator whose observation is already a Dict holding every view name passes through as it is
    (:func:`dict_view_spaces`: the views in spec order, then its other keys as extras, values untouched).
    """

    def __init__(self, env: gym.Env, views: str | Path | Sequence[ViewSpec]):
        gym.utils.RecordConstructorArgs.__init__(self, views=views)
        gym.ObservationWrapper.__init__(self, env)
        self.views = _views_of(views)
        self._dict_source = holds_views(env.observation_space, self.views)
        if self._dict_source:
            self.observation_space = dict_view_spaces(env.observation_space, self.views)
        else:
            self.observation_space = view_spaces(env.observation_space, self.views)
        self._index = [(v.name, np.asarray(v.indices)) for v in self.views]

    def observation(self, observation: Any) -> dict[str, np.ndarray]:
        if self._dict_source:
            return {k: observation[k] for k in self.observation_space.spaces}
        obs = np.asarray(observation, dtype=np.float32)
        return {name: obs[idx] for name, idx in self._index}

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        # BipedalWalker returns a numpy.float32 reward, which SB3's env checker rejects
        return self.observation(obs), float(reward), terminated, truncated, info


def _in_dtype(fill: np.ndarray, space: spaces.Space) -> np.ndarray:
    """A fill value in the dtype of an integer ``Box`` view (an image view's uint8: rounded, clipped)."""
    if isinstance(space, spaces.Box) and np.issubdtype(space.dtype, np.integer):
        return np.clip(np.rint(fill), space.low, space.high).astype(space.dtype)
    return fill


class MissingViews(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Hide views by a missing-view pattern (paper 5.1, E.2.2, 5.3), one mask drawn per episode.

    At every ``reset`` a mask ``bool[T, V]`` is drawn with ``pattern.sample(T, V, rng)``, T = the env's
    ``max_episode_steps`` (1600 for BipedalWalker-v3, from ``env.spec``; ``horizon`` when there is none;
    another block of T is drawn if an episode runs longer). At step t the current row is
    ``current_mask`` and ``info["view_mask"]`` (True = observed) and every missing view's observation is
    REPLACED by its fill value (``fill``: the train means for Vanilla-RL; zeros by default), so nothing
    above this wrapper can see a missing view's true value. Observation keys after the views (the extras of a
    Dict-of-views simulator, e.g. Metaworld's ``gripper``) pass through untouched; an image view's fill is
    rounded to its uint8 space.

    Seeding: the constructor ``seed`` seeds the mask stream; ``reset(seed=s)`` reseeds it from ``s``
    (and reseeds the simulator as usual). Same seeds -> same masks. The mask stream is salted so it is
    not the simulator's own random stream.
    """

    def __init__(self, env: gym.Env, pattern: str | MissingPattern = "none", seed: int | None = None,
                 fill: Mapping[str, Any] | str | Path | None = None, views: Sequence[ViewSpec] | None = None,
                 horizon: int = 1600):
        gym.utils.RecordConstructorArgs.__init__(self, pattern=pattern, seed=seed, fill=fill, views=views,
                                                 horizon=horizon)
        gym.Wrapper.__init__(self, env)
        if not isinstance(env.observation_space, spaces.Dict):
            raise TypeError("MissingViews needs a Dict-of-views observation: wrap with MultiViewObservation first")
        self.views = list(views) if views is not None else list(env.get_wrapper_attr("views"))
        names = [v.name for v in self.views]
        if list(env.observation_space.spaces)[:len(names)] != names:   # views first; extras may follow
            raise ViewSpecError(f"observation keys {list(env.observation_space.spaces)} differ from views {names}")
        self.pattern = parse_pattern(pattern, names) if isinstance(pattern, str) else pattern
        self.fill = {n: _in_dtype(x, env.observation_space[n]) for n, x in load_fill(fill, self.views).items()}
        check_fill(self.fill, env.observation_space)
        spec = env.spec
        self.horizon = int(spec.max_episode_steps) if spec is not None and spec.max_episode_steps else int(horizon)
        self._stream = MaskStream(self.pattern, len(self.views), self.horizon, seed)
        self.current_mask = np.ones(len(self.views), dtype=bool)
        self._extras = list(env.observation_space.spaces)[len(names):]

    @property
    def episode_masks(self) -> np.ndarray:
        """The mask rows drawn for the current episode so far ``bool[T', V]`` (a copy)."""
        return self._stream.masks.copy()

    def _apply(self, obs: dict[str, np.ndarray], info: dict[str, Any], mask: np.ndarray
               ) -> tuple[dict[str, np.ndarray], dict]:
        self.current_mask = mask.copy()
        out = {}
        for i, v in enumerate(self.views):
            out[v.name] = obs[v.name] if mask[i] else self.fill[v.name].copy()
        for k in self._extras:   # not views (Metaworld's gripper state): never hidden
            out[k] = obs[k]
        info = dict(info)
        info["view_mask"] = mask.copy()
        return out, info

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        return self._apply(obs, info, self._stream.reset(seed))

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        obs, info = self._apply(obs, info, self._stream.advance())
        return obs, float(reward), terminated, truncated, info


class MeanImputationFlatten(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Vanilla-RL's observation (paper D.1): the Dict views concatenated into one flat vector.

    Missing views are already replaced by their fill value (the train means) by :class:`MissingViews`
    below, so the stack ``MultiViewObservation -> MissingViews(fill=train means) -> MeanImputationFlatten``
    is mean imputation. Order: the views' spec order (angles, angular_speeds, hull_velocity, contacts,
    lidar for BipedalWalker), or with ``source_order=True`` every entry back at its flat-observation index.
    """

    def __init__(self, env: gym.Env, views: Sequence[ViewSpec] | None = None, source_order: bool = False):
        gym.utils.RecordConstructorArgs.__init__(self, views=views, source_order=source_order)
        gym.ObservationWrapper.__init__(self, env)
        self.views = list(views) if views is not None else list(env.get_wrapper_attr("views"))
        src = env.observation_space
        if not isinstance(src, spaces.Dict):
            raise TypeError("MeanImputationFlatten needs a Dict-of-views observation")
        names = [v.name for v in self.views]
        low = np.concatenate([src[n].low.reshape(-1) for n in names]).astype(np.float32)
        high = np.concatenate([src[n].high.reshape(-1) for n in names]).astype(np.float32)
        self._perm: np.ndarray | None = None
        if source_order:
            idx = np.concatenate([np.asarray(v.indices) for v in self.views])
            if sorted(idx.tolist()) != list(range(len(idx))):
                raise ViewSpecError(f"source_order needs view indices covering 0..{len(idx) - 1} once each")
            self._perm = np.argsort(idx)
            low, high = low[self._perm], high[self._perm]
        self._names = names
        self.observation_space = spaces.Box(low, high, dtype=np.float32)

    def observation(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        flat = np.concatenate([np.asarray(observation[n], np.float32).reshape(-1) for n in self._names])
        return flat if self._perm is None else flat[self._perm]


class _RepresentationWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Shared plumbing: Dict views + the mask from ``info["view_mask"]`` + the action just taken."""

    def __init__(self, env: gym.Env, model_views: Sequence[ViewSpec]):
        gym.Wrapper.__init__(self, env)
        if not isinstance(env.observation_space, spaces.Dict):
            raise TypeError(f"{type(self).__name__} needs a Dict-of-views observation below it "
                            "(MultiViewObservation [-> MissingViews])")
        env_views = list(env.get_wrapper_attr("views"))
        check_compatible(list(model_views), env_views, "environment")
        self.views = env_views
        self._names = [v.name for v in env_views]
        self._sizes = [v.size for v in env_views]
        self._d_max = max(self._sizes)
        self._vec = np.zeros((len(env_views), self._d_max), np.float32)
        self.action_encoding = ActionEncoding.from_space(env.action_space)   # a_{t-1} as the model sees it
        self._zero_action = self.action_encoding.zeros()

    def _mask(self, info: Mapping[str, Any]) -> np.ndarray:
        m = info.get("view_mask")
        if m is None:
            return np.ones(len(self._names), dtype=bool)
        m = np.asarray(m, dtype=bool)
        if m.shape != (len(self._names),):
            raise ValueError(f"info['view_mask'] has shape {m.shape}, expected ({len(self._names)},)")
        return m

    def _pack(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        for i, (name, d) in enumerate(zip(self._names, self._sizes)):
            self._vec[i, :d] = np.asarray(obs[name], np.float32).reshape(-1)
        return self._vec

    def _represent(self, prev_action: np.ndarray, obs: Mapping[str, np.ndarray], mask: np.ndarray,
                   first: bool) -> np.ndarray:
        raise NotImplementedError

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        return self._represent(self._zero_action, obs, self._mask(info), True), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        # a_{t-1} as the simulator applied it (BipedalWalker clips to [-1, 1]; SB3 clips before env.step), or
        # the one-hots of a multi-discrete action
        a = self.action_encoding.encode(action)
        return self._represent(a, obs, self._mask(info), False), float(reward), terminated, truncated, info


def _load_representation_model(model_or_path: Any, views: Sequence[ViewSpec]) -> Any:
    if isinstance(model_or_path, (str, Path)):
        from f2c_core.checkpoint import load_model

        model, _ = load_model(model_or_path, expected_views=views, what="environment")
        return model
    return model_or_path


class BeliefObservation(_RepresentationWrapper):
    """The frozen MV-SSM's belief as the observation (paper 5.1: PPO on the pretrained latent state).

    Per step: ``(mean, logvar) = MVSSM.step(belief_{t-1}, a_{t-1}, views_t, mask_t)`` run by
    :class:`f2c_core.fast_step.NumpyBeliefFilter` (Eq. 11), or for a model with image views (Metaworld's cameras)
    by :class:`f2c_ros.belief_core.TorchBeliefFilter` (``MVSSM.step`` at batch 1, the images as uint8: what the
    ROS belief node runs for such a model, :func:`f2c_ros.belief_core.make_belief_filter`). At ``reset`` the
    filter restarts (N(0, I) prior, a_{-1} = 0); after ``step(a)``, ``a`` (clipped to the action space) is the
    previous action. The mask is read from ``info["view_mask"]`` (written by :class:`MissingViews`, which must be
    BELOW this wrapper; without it all views are present). Missing views' values (their fill) are never used: they
    are masked out of the fusion. Observation: ``Box(latent_dim)`` (the mean), or ``Box(2 latent_dim)`` = [mean, logvar]
    with ``use_variance=True``.
    """

    def __init__(self, env: gym.Env, checkpoint_or_model: Any, use_variance: bool = False):
        from f2c_core.fast_step import NumpyBeliefFilter
        from f2c_core.mvssm import MVSSM

        gym.utils.RecordConstructorArgs.__init__(self, _disable_deepcopy=True, checkpoint_or_model=checkpoint_or_model,
                                                 use_variance=use_variance)
        views = list(env.get_wrapper_attr("views"))
        model = _load_representation_model(checkpoint_or_model, views)
        if not isinstance(model, MVSSM):
            raise TypeError(f"BeliefObservation needs an MV-SSM (f2c, slac or mvtcae), got {type(model).__name__}; "
                            "use CMCObservation for a CMC checkpoint")
        super().__init__(env, model.views)
        if model.action_dim != self._zero_action.shape[0]:
            raise ValueError(f"model action_dim {model.action_dim} != env action size {self._zero_action.shape[0]}")
        self.model = model
        self._torch = bool(model.image_views)
        if self._torch:
            from f2c_ros.belief_core import TorchBeliefFilter

            self.filter = TorchBeliefFilter(model)
        else:
            self.filter = NumpyBeliefFilter.from_model(model)
        self.episode_clamp_hits = 0
        """Steps of the current episode whose belief mean reached the +-MEAN_LIMIT clamp (a diverging belief)."""
        self.use_variance = bool(use_variance)
        D = model.cfg.latent_dim
        self.latent_dim = D
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2 * D if use_variance else D,), dtype=np.float32)

    def _represent(self, prev_action: np.ndarray, obs: Mapping[str, np.ndarray], mask: np.ndarray,
                   first: bool) -> np.ndarray:
        if first:
            self.filter.reset()
            self.episode_clamp_hits = 0
        hits = self.filter.clamp_hits
        if self._torch:       # the views as they are (images uint8), missing ones not given (masked out anyway)
            views = {n: (obs[n] if mask[i] else None) for i, n in enumerate(self._names)}
            mean, logvar = self.filter.step_views(prev_action, views, mask)
        else:
            mean, logvar = self.filter.step(prev_action, self._pack(obs), mask)
        self.episode_clamp_hits += self.filter.clamp_hits - hits
        if self.use_variance:
            return np.concatenate([mean, logvar]).astype(np.float32)
        return np.array(mean, dtype=np.float32)


class CMCObservation(_RepresentationWrapper):
    """CMC's representation as the observation: the average of the AVAILABLE views' L2-normalised
    embeddings (:meth:`f2c_core.cmc.CMC.represent` with the step's mask; zeros if no view is present).
    Same wrapper order as :class:`BeliefObservation`; CMC has no transition, so no state across steps."""

    def __init__(self, env: gym.Env, checkpoint_or_model: Any):
        from f2c_core.cmc import CMC

        gym.utils.RecordConstructorArgs.__init__(self, _disable_deepcopy=True, checkpoint_or_model=checkpoint_or_model)
        views = list(env.get_wrapper_attr("views"))
        model = _load_representation_model(checkpoint_or_model, views)
        if not isinstance(model, CMC):
            raise TypeError(f"CMCObservation needs a CMC model, got {type(model).__name__}")
        super().__init__(env, model.views)
        self.model = model.eval()
        D = model.cfg.latent_dim
        self.latent_dim = D
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(D,), dtype=np.float32)

    def _represent(self, prev_action: np.ndarray, obs: Mapping[str, np.ndarray], mask: np.ndarray,
                   first: bool) -> np.ndarray:
        import torch

        with torch.inference_mode():
            vec = torch.from_numpy(self._pack(obs)).unsqueeze(0)
            z = self.model.represent(vec, (), torch.from_numpy(mask).unsqueeze(0))
        return z[0].numpy().astype(np.float32)


# ---------------------------------------------------------------------------------------------- factory
def make_multiview_env(views_yaml: str | Path, pattern: str | MissingPattern = "none",
                     seed: int | None = 0, representation: str | Path | None = None,
                     fill: Mapping[str, Any] | str | Path | None = None, *, use_variance: bool = False,
                     max_episode_steps: int | None = None, render_mode: str | None = None,
                     env_kwargs: Mapping[str, Any] | None = None) -> gym.Env:
    """The multi-view env the pipelines train and evaluate policies on.

    views_yaml: scenario YAML (env id, action, views with indices). pattern: missing-view pattern spec
    (``none``, ``random_k:K``, ``fixed:lidar``, ... see :mod:`f2c_core.missing`). seed: seeds the mask
    stream and the action space (``reset(seed=...)`` reseeds both the simulator and the masks; give each
    vectorised copy its own seed). representation: ``None``/``"raw"`` (Dict of views), ``"vanilla"``
    (flat mean-imputed vector) or a checkpoint path (F2C/SLAC/MVTCAE -> belief mean, CMC -> embedding).
    fill: fill values of missing views (mapping, or a TRAIN-split ``Trajectories`` npz whose per-view means
    are used; zeros when None; Vanilla-RL needs the train means). use_variance: belief mean + logvar.
    max_episode_steps: override the step limit (default: the registered one, 1600 for BipedalWalker).
    env_kwargs: the simulator's constructor arguments (e.g. Metaworld's ``{"task": "hammer-v3"}``).
    """
    scen = load_scenario(views_yaml)
    kwargs: dict[str, Any] = dict(env_kwargs or {})
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = int(max_episode_steps)
    if render_mode is not None:
        kwargs["render_mode"] = render_mode
    env: gym.Env = gym.make(scen.env_id, **kwargs)
    check_action_space(env.action_space, scen)
    env = MultiViewObservation(env, scen.views)
    env = MissingViews(env, pattern, seed=seed, fill=fill, horizon=scen.max_episode_steps or 1600)
    if seed is not None:
        env.action_space.seed(int(seed))
    return wrap_representation(env, representation, use_variance=use_variance)


def wrap_representation(env: gym.Env, representation: str | Path | None = None, *,
                        use_variance: bool = False) -> gym.Env:
    """Put the policy's representation on a raw Dict-of-views stack (``MultiViewObservation -> MissingViews``,
    :func:`make_multiview_env` with ``representation=None``): ``None``/``"raw"`` returns ``env`` itself,
    ``"vanilla"`` adds :class:`MeanImputationFlatten`, a checkpoint path :class:`BeliefObservation` (F2C, SLAC,
    MVTCAE; ``use_variance``: mean + logvar) or :class:`CMCObservation` (CMC). A wrapper put on the raw stack
    before this one sees the views as the representation does (:mod:`sim_bridges.record` records them so)."""
    rep = None if representation is None else str(representation)
    if rep in (None, "raw"):
        return env
    if rep == "vanilla":
        return MeanImputationFlatten(env)
    path = Path(rep)
    if not path.exists():
        raise FileNotFoundError(f"representation must be 'raw', 'vanilla' or a checkpoint path; {rep!r} is none")
    from f2c_core.checkpoint import read_checkpoint

    if read_checkpoint(path)["method"] == "cmc":
        return CMCObservation(env, path)
    return BeliefObservation(env, path, use_variance=use_variance)

"""Missing-view patterns (paper 5.1, 5.3, E.2.2), all seeded by a ``numpy.random.Generator``.

Every pattern draws a whole-episode availability mask ``m[t, v]`` (True = view v observed at step t)
with :meth:`MissingPattern.sample`. Wrappers draw one mask per episode for the episode's step limit.

Patterns and their spec strings (:func:`parse_pattern`):
  ``none``                     every view present
  ``random_k:K``               K views drawn uniformly at random are dropped at EVERY step (5.1)
  ``fixed:NAME,NAME``          those views missing for the whole episode (E.2.2 "fixed missing views")
  ``fixed_k:K``                K views drawn once per episode, missing for the whole episode
  ``rate:ETA``                 per-trajectory missing rate eta = sum_v U_v / (V T), at least one view
                               kept at every step (5.3, Zhang et al. 2019)
  ``burst:P:LEN``              each view independently drops out with probability P per step for a
                               stretch of geometric length with mean LEN steps, then comes back
  ``random_k_per_step[:KMAX]`` at every step k is drawn uniformly in 0..KMAX (default V-1), then k random
                               views are dropped (one policy trained across every k)
  ``mix:A|B|...``              each episode follows one of the patterns A, B, ... drawn uniformly (e.g.
                               ``mix:none|fixed:lidar|random_k:1|random_k:2``: the demo's conditions)

Mask streams (:class:`MaskStream`, :func:`episode_mask`): how an env draws its masks episode after episode,
seeded and salted apart from the simulator's own stream. The gym wrappers, the batched policy-stage env and
the ROS sensors (lockstep masks) all draw through them, so a sensor process needs numpy only (no torch, no
gymnasium) to mask its view exactly as the gym path does.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


class MissingPattern:
    """Base class: ``sample(T, V, rng) -> bool[T, V]``."""

    spec: str = "none"

    def sample(self, T: int, V: int, rng: np.random.Generator) -> np.ndarray:
        return np.ones((T, V), dtype=bool)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.spec!r})"


class NoMissing(MissingPattern):
    spec = "none"


@dataclass(repr=False)
class RandomK(MissingPattern):
    """Drop ``k`` views chosen uniformly at random at every step (paper 5.1)."""

    k: int

    @property
    def spec(self) -> str:  # type: ignore[override]
        return f"random_k:{self.k}"

    def sample(self, T: int, V: int, rng: np.random.Generator) -> np.ndarray:
        if not 0 <= self.k <= V:
            raise ValueError(f"random_k: k={self.k} must lie in [0, V={V}]")
        # argsort of uniform noise = one random permutation per step, vectorised
        order = np.argsort(rng.random((T, V)), axis=1)
        mask = np.ones((T, V), dtype=bool)
        np.put_along_axis(mask, order[:, : self.k], False, axis=1)
        return mask


@dataclass(repr=False)
class FixedSubset(MissingPattern):
    """The views with the given indices are missing for the whole episode (E.2.2)."""

    missing: tuple[int, ...]

    @property
    def spec(self) -> str:  # type: ignore[override]
        return "fixed:" + ",".join(str(i) for i in self.missing)

    def sample(self, T: int, V: int, rng: np.random.Generator) -> np.ndarray:
        mask = np.ones((T, V), dtype=bool)
        for i in self.missing:
            if not 0 <= i < V:
                raise ValueError(f"fixed: view index {i} out of range for V={V}")
            mask[:, i] = False
        return mask


@dataclass(repr=False)
class FixedK(MissingPattern):
    """``k`` views drawn once per episode are missing for all of it."""

    k: int

    @property
    def spec(self) -> str:  # type: ignore[override]
        return f"fixed_k:{self.k}"

    def sample(self, T: int, V: int, rng: np.random.Generator) -> np.ndarray:
        if not 0 <= self.k <= V:
            raise ValueError(f"fixed_k: k={self.k} must lie in [0, V={V}]")
        mask = np.ones((T, V), dtype=bool)
        mask[:, rng.choice(V, size=self.k, replace=False)] = False
        return mask


@dataclass(repr=False)
class MissingRate(MissingPattern):
    """Per-trajectory missing rate ``eta`` with one view always kept (Zhang et al. 2019, paper 5.3).

    Exactly ``round(eta * V * T)`` of the ``V * T`` entries are dropped, uniformly among the entries
    that are not the one view kept per step, so each step keeps at least one view.
    """

    eta: float

    @property
    def spec(self) -> str:  # type: ignore[override]
        return f"rate:{self.eta:g}"

    def sample(self, T: int, V: int, rng: np.random.Generator) -> np.ndarray:
        if not 0.0 <= self.eta <= (V - 1) / V:
            raise ValueError(f"rate: eta={self.eta} must lie in [0, (V-1)/V={(V - 1) / V:.3f}] "
                             "to keep one view per step")
        mask = np.ones((T, V), dtype=bool)
        keep = rng.integers(V, size=T)
        droppable = np.ones((T, V), dtype=bool)
        droppable[np.arange(T), keep] = False
        cells = np.flatnonzero(droppable)
        n_drop = int(round(self.eta * V * T))
        mask.flat[rng.choice(cells, size=n_drop, replace=False)] = False
        return mask


@dataclass(repr=False)
class Bursts(MissingPattern):
    """Each view goes missing with probability ``p`` per step, for ~Geometric(1/mean_len) steps."""

    p: float
    mean_len: float

    @property
    def spec(self) -> str:  # type: ignore[override]
        return f"burst:{self.p:g}:{self.mean_len:g}"

    def sample(self, T: int, V: int, rng: np.random.Generator) -> np.ndarray:
        if not (0.0 <= self.p <= 1.0 and self.mean_len >= 1.0):
            raise ValueError(f"burst: need 0 <= p <= 1 and mean_len >= 1, got {self.p}, {self.mean_len}")
        mask = np.ones((T, V), dtype=bool)
        starts = rng.random((T, V)) < self.p
        lengths = rng.geometric(1.0 / self.mean_len, size=(T, V))
        for t, v in zip(*np.nonzero(starts)):
            mask[t : t + lengths[t, v], v] = False
        return mask


@dataclass(repr=False)
class RandomKPerStep(MissingPattern):
    """At EVERY step draw k uniformly in ``0..k_max`` (``k_max=None``: V-1), then drop k views chosen uniformly
    at random (paper 5.1's per-step sampling with a random k), so one policy is trained across all k."""

    k_max: int | None = None

    @property
    def spec(self) -> str:  # type: ignore[override]
        return "random_k_per_step" + ("" if self.k_max is None else f":{self.k_max}")

    def sample(self, T: int, V: int, rng: np.random.Generator) -> np.ndarray:
        k_max = V - 1 if self.k_max is None else self.k_max
        if not 0 <= k_max <= V:
            raise ValueError(f"random_k_per_step: k_max={k_max} must lie in [0, V={V}]")
        k = rng.integers(0, k_max + 1, size=T)                          # [T]
        rank = np.argsort(np.argsort(rng.random((T, V)), axis=1), axis=1)  # a random permutation rank per step
        return rank >= k[:, None]                                         # the k lowest-ranked views are dropped


@dataclass(repr=False)
class EpisodeMixture(MissingPattern):
    """Each :meth:`sample` (one episode's mask block) follows one of ``parts``, drawn uniformly from the same
    generator, so a policy trained on it sees every condition in equal shares of its episodes."""

    parts: tuple[MissingPattern, ...]

    @property
    def spec(self) -> str:  # type: ignore[override]
        return "mix:" + "|".join(p.spec for p in self.parts)

    def sample(self, T: int, V: int, rng: np.random.Generator) -> np.ndarray:
        return self.parts[int(rng.integers(len(self.parts)))].sample(T, V, rng)


def parse_pattern(spec: str, view_names: Sequence[str] | None = None) -> MissingPattern:
    """Build a pattern from its spec string (see the module docstring)."""
    name, _, arg = spec.strip().partition(":")
    try:
        if name == "mix":
            parts = [s for s in arg.split("|") if s.strip()]
            if not parts:
                raise ValueError("mix: needs at least one pattern, e.g. mix:none|random_k:1")
            return EpisodeMixture(tuple(parse_pattern(s, view_names) for s in parts))
        if name == "random_k_per_step":
            return RandomKPerStep(int(arg) if arg else None)
        if name in ("none", "", "complete"):
            return NoMissing()
        if name == "random_k":
            return RandomK(int(arg))
        if name == "fixed_k":
            return FixedK(int(arg))
        if name == "rate":
            return MissingRate(float(arg))
        if name == "burst":
            p, _, length = arg.partition(":")
            return Bursts(float(p), float(length or 10))
        if name == "fixed":
            items = [s for s in arg.split(",") if s]
            idx = []
            for s in items:
                if s.isdigit():
                    idx.append(int(s))
                elif view_names is not None and s in view_names:
                    idx.append(list(view_names).index(s))
                else:
                    raise ValueError(f"unknown view {s!r} (views: {list(view_names or [])})")
            return FixedSubset(tuple(idx))
    except ValueError as e:
        raise ValueError(f"bad missing-view pattern {spec!r}: {e}") from None
    raise ValueError(f"unknown missing-view pattern {spec!r}; expected none, random_k:K, fixed:V1,V2, "
                     "fixed_k:K, rate:ETA, burst:P:LEN, random_k_per_step[:KMAX] or mix:A|B|...")


# ---------------------------------------------------------------------------------------------- mask streams
_MASK_SEED_SALT = 0x5EED_3A5C
"""Mixed into every mask seed so the mask stream differs from the simulator's stream of the same seed."""


def _mask_rng(seed: int | None) -> np.random.Generator:
    return np.random.default_rng(None if seed is None else [int(seed), _MASK_SEED_SALT])


def draw_masks(pattern: MissingPattern, rng: np.random.Generator, T: int, V: int, rows: int = 0,
               masks: np.ndarray | None = None) -> np.ndarray:
    """Extend ``masks`` (none: start empty) by whole blocks ``pattern.sample(T, V, rng)`` until it has at
    least ``rows`` rows and at least one block: exactly how :class:`MaskStream` draws an episode's mask (one
    block at reset, another block from the same stream when an episode outlives it)."""
    out = masks if masks is not None else np.ones((0, V), dtype=bool)
    while len(out) < max(int(rows), 1):
        out = np.concatenate([out, pattern.sample(T, V, rng)], 0)
    return out


def episode_mask(pattern: str | MissingPattern, seed: int, episode_index: int, T: int, V: int,
                 rows: int | None = None, view_names: Sequence[str] | None = None) -> np.ndarray:
    """The mask ``bool[R, V]`` (R = T, or more blocks of T to cover ``rows``) that a :class:`MaskStream` seeded
    ``seed`` (as ``sim_bridges.bipedal.env.MissingViews`` seeds it) draws for an episode started with
    ``reset(seed=seed + episode_index)``, which is how the ROS simulator (``sim_bridges.bipedal.node``) seeds
    episode ``episode_index``; the lockstep sensors (``f2c_ros.nodes.sensor``) mask their view with it. Pure: same
    arguments, same mask.

    ``view_names`` resolves ``fixed:NAME`` patterns given as strings.
    """
    pat = parse_pattern(pattern, view_names) if isinstance(pattern, str) else pattern
    rng = _mask_rng(int(seed) + int(episode_index))
    return draw_masks(pat, rng, int(T), int(V), rows=int(rows or T))


class MaskStream:
    """The view masks of one env, episode after episode (what :class:`sim_bridges.bipedal.env.MissingViews` applies).

    At each :meth:`reset` a block ``pattern.sample(T, V, rng)`` is drawn (T = ``horizon``), and another block
    from the same stream when an episode outlives it. The stream is seeded by ``seed`` and reseeded by
    ``reset(seed=s)``; it is salted so it is not the simulator's own random stream.
    """

    def __init__(self, pattern: MissingPattern, n_views: int, horizon: int, seed: int | None = None):
        self.pattern, self.n_views, self.horizon = pattern, int(n_views), int(horizon)
        self._rng = _mask_rng(seed)
        self.masks = np.ones((self.horizon, self.n_views), dtype=bool)
        self.t = 0

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Start an episode (reseeding the stream when ``seed`` is given); returns its first mask row."""
        if seed is not None:
            self._rng = _mask_rng(seed)
        self.masks = draw_masks(self.pattern, self._rng, self.horizon, self.n_views)
        self.t = 0
        return self.masks[0]

    def advance(self) -> np.ndarray:
        """The mask row of the episode's next step (drawing another block when the episode outlives T)."""
        self.t += 1
        if self.t >= len(self.masks):
            self.masks = draw_masks(self.pattern, self._rng, self.horizon, self.n_views, rows=self.t + 1,
                                    masks=self.masks)
        return self.masks[self.t]

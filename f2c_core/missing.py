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


def parse_pattern(spec: str, view_names: Sequence[str] | None = None) -> MissingPattern:
    """Build a pattern from its spec string (see the module docstring)."""
    name, _, arg = spec.strip().partition(":")
    try:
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
                     "fixed_k:K, rate:ETA or burst:P:LEN")

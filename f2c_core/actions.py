"""The previous action a_{t-1} as the MV-SSM's transition prior sees it (paper Eq. 11: r^0(s_t | s_{t-1}, a_{t-1})).

A continuous action (BipedalWalker: 4 torques in [-1, 1]) enters as the floats the simulator applied (clipped
to the action box). A multi-discrete action (the SUMO grid: the next green phase of each of 4 junctions, 4 phases
each) enters as the concatenated one-hots of its components, ``sum(nvec)`` floats (16 in SUMO): the phase index
itself is a category, not a magnitude. Datasets (:class:`f2c_core.dataset.Trajectories`) store actions encoded,
so pretraining, the gym wrappers and the belief node all feed the model the same vector.

An action received from outside (the ROS simulator node, the belief node) is checked with
:meth:`ActionEncoding.check` first, the one rule both apply: the right number of finite values and, for a
multi-discrete action, integers in ``[0, nvec)``; a violation raises :class:`InvalidAction` with a ``reason``
the nodes count by.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["ACTION_REASONS", "ActionEncoding", "InvalidAction"]

ACTION_REASONS = ("malformed", "wrong_length", "non_finite", "not_integer", "out_of_range")
"""Why :meth:`ActionEncoding.check` refuses an action, in the order the checks run."""


class InvalidAction(ValueError):
    """An action :meth:`ActionEncoding.check` refuses; ``reason`` is one of :data:`ACTION_REASONS`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


class ActionEncoding:
    """Box actions -> clipped floats; multi-discrete actions -> concatenated one-hots.

    Args:
        size: Number of floats of a continuous action (``nvec`` None).
        low, high: Its bounds (clip), broadcast to ``size``; None = no clipping.
        nvec: Categories per component of a multi-discrete action (then ``size``, ``low``, ``high`` unused).
    """

    def __init__(self, size: int = 0, low: Any = None, high: Any = None, nvec: Sequence[int] | None = None):
        self.nvec = None if nvec is None else tuple(int(n) for n in nvec)
        if self.nvec is not None:
            if not self.nvec or min(self.nvec) < 1:
                raise ValueError(f"nvec must be positive category counts, got {list(self.nvec)}")
            self.dim = int(sum(self.nvec))
            self.raw_shape: tuple[int, ...] = (len(self.nvec),)
            self._offsets = np.concatenate([[0], np.cumsum(self.nvec)[:-1]]).astype(np.int64)
        else:
            if int(size) < 1:
                raise ValueError(f"a continuous action needs a positive size, got {size}")
            self.dim = int(size)
            self.raw_shape = (self.dim,)
        self.low = None if low is None or self.nvec else np.broadcast_to(np.asarray(low, np.float32), (self.dim,))
        self.high = None if high is None or self.nvec else np.broadcast_to(np.asarray(high, np.float32), (self.dim,))

    @classmethod
    def from_space(cls, space: Any) -> ActionEncoding:
        """From a gymnasium action space: ``Box`` (1-D), ``MultiDiscrete`` (1-D) or ``Discrete``."""
        from gymnasium import spaces

        if isinstance(space, spaces.Box) and len(space.shape) == 1:
            return cls(space.shape[0], space.low, space.high)
        if isinstance(space, spaces.MultiDiscrete) and space.nvec.ndim == 1:
            if (np.asarray(space.start) != 0).any():
                raise ValueError(f"{space}: multi-discrete actions must start at 0")
            return cls(nvec=space.nvec.tolist())
        if isinstance(space, spaces.Discrete):
            if int(space.start) != 0:
                raise ValueError(f"{space}: discrete actions must start at 0")
            return cls(nvec=[int(space.n)])
        raise TypeError(f"no action encoding for {space} (a 1-D Box, MultiDiscrete or Discrete is needed)")

    @property
    def discrete(self) -> bool:
        return self.nvec is not None

    def zeros(self) -> np.ndarray:
        """a_{-1}: no action before the first step (all zeros, also for one-hots: no category)."""
        return np.zeros(self.dim, np.float32)

    def check(self, action: Any) -> np.ndarray:
        """A received action as the simulator applies it, or :class:`InvalidAction`.

        Continuous: ``raw_shape[0]`` finite floats -> float32 (not clipped: :meth:`encode` and the simulator
        clip). Multi-discrete: ``len(nvec)`` values that are integers (checked at the precision given: pass the
        float64 of the wire, not a float32 cast) in ``[0, nvec)`` -> int64.
        """
        a = np.asarray(action)
        if a.dtype.kind not in "biuf":
            raise InvalidAction("malformed", f"an action must be numbers, got {a.dtype}")
        n = self.raw_shape[0]
        if a.size != n:
            raise InvalidAction("wrong_length", f"{a.size} action values, expected {n}")
        a = a.reshape(n)
        if a.dtype.kind == "f" and not np.isfinite(a).all():
            raise InvalidAction("non_finite", f"NaN/Inf at action index {np.flatnonzero(~np.isfinite(a)).tolist()}")
        if self.nvec is None:
            with np.errstate(over="ignore"):
                out = a.astype(np.float32)
            if not np.isfinite(out).all():
                raise InvalidAction("non_finite", "action values out of the float32 range")
            return out
        idx = np.rint(a).astype(np.int64) if a.dtype.kind == "f" else a.astype(np.int64)
        if (idx != a).any():
            raise InvalidAction("not_integer", f"multi-discrete action {a.tolist()}: the values must be integers")
        if (idx < 0).any() or (idx >= np.asarray(self.nvec)).any():
            raise InvalidAction("out_of_range", f"multi-discrete action {idx.tolist()}: component i must lie in "
                                                f"[0, nvec[i]), nvec = {list(self.nvec)}")
        return idx

    def encode(self, action: Any) -> np.ndarray:
        """One action -> float32 [dim]."""
        return self.encode_batch(np.asarray(action).reshape(1, -1))[0]

    def encode_batch(self, actions: Any) -> np.ndarray:
        """Actions [N, raw] -> float32 [N, dim]."""
        a = np.asarray(actions)
        if a.ndim != 2 or a.shape[1] != self.raw_shape[0]:
            raise ValueError(f"actions of shape {a.shape}, expected [N, {self.raw_shape[0]}]")
        if self.nvec is None:
            out = a.astype(np.float32, copy=True)
            if self.low is not None:
                np.clip(out, self.low, self.high, out=out)
            return out
        idx = a.astype(np.int64)
        if (idx != a).any() or (idx < 0).any() or (idx >= np.asarray(self.nvec)).any():
            raise ValueError(f"multi-discrete actions must be integers in [0, nvec) = {list(self.nvec)}")
        out = np.zeros((a.shape[0], self.dim), np.float32)
        out[np.arange(a.shape[0])[:, None], idx + self._offsets] = 1.0
        return out

    def decode(self, encoded: Any) -> np.ndarray:
        """The inverse of :meth:`encode` for a multi-discrete action (argmax per component); a continuous action
        is returned as float32."""
        e = np.asarray(encoded, np.float32).reshape(self.dim)
        if self.nvec is None:
            return e.copy()
        return np.array([int(np.argmax(e[o:o + n])) for o, n in zip(self._offsets, self.nvec)], np.int64)

"""The previous action a_{t-1} as the MV-SSM's transition prior sees it (paper Eq. 11: r^0(s_t | s_{t-1}, a_{t-1})).

A continuous action (BipedalWalker: 4 torques in [-1, 1]) enters as the floats the simulator applied (clipped
to the action box). A multi-discrete action (the SUMO grid: the next green phase of each of 4 junctions, 4 phases
each) enters as the concatenated one-hots of its components, ``sum(nvec)`` floats (16 in SUMO): the phase index
itself is a category, not a magnitude. Datasets (:class:`f2c_core.dataset.Trajectories`) store actions encoded,
so pretraining, the gym wrappers and the belief node all feed the model the same vector.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["ActionEncoding"]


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

"""The belief step (Eq. 11) for N independent streams at once, in numpy: :class:`BatchBeliefFilter`.

The policy stage runs one belief filter per simulator copy. Calling the one-stream
:class:`f2c_core.fast_step.NumpyBeliefFilter` N times per vectorised step costs N times its per-call overhead;
this filter runs the same math for all N streams in one set of batched products:

    1 / sigma_t^2 = 1 / (sigma_t^0)^2 + sum_{v available} 1 / (sigma_t^v)^2 (+ EPS),
    mu_t = sigma_t^2 (mu_t^0 / (sigma_t^0)^2 + sum_{v available} mu_t^v / (sigma_t^v)^2),

with (mu^v, sigma^v) from the per-view encoders r^v(s_t | o_t^v) and (mu^0, sigma^0) from the transition prior
r^0(s_t | s_{t-1}, a_{t-1}), N(0, I) at a stream's first step after :meth:`BatchBeliefFilter.reset` and always
for transition='none'. Each stream has its own start flag, so streams start episodes at different steps, as
the envs of a vectorised environment do.

Results equal the one-stream filter (and ``MVSSM.step``) up to float32 rounding of the summation order;
tests/test_batch_filter.py checks atol 1e-5 over episodes with resets and all-missing steps.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .fast_step import model_arrays
from .gaussian import EPS, LOGVAR_MAX, LOGVAR_MIN, MEAN_LIMIT

if TYPE_CHECKING:
    from .mvssm import MVSSM

__all__ = ["BatchBeliefFilter"]

_F32 = np.float32


def _sigmoid(x: np.ndarray) -> np.ndarray:
    """0.5 + 0.5 tanh(x / 2): the logistic function without exp overflow warnings."""
    return 0.5 + 0.5 * np.tanh(0.5 * x)


class BatchBeliefFilter:
    """N-stream belief filter running :meth:`MVSSM.step`'s math (Eq. 11) in numpy float32.

    State per stream: the belief mean and log-variance over s_{t-1} ([N, D] each), the recurrent state of the
    prior ([N, H]: the GRU's h for transition='gru'; [N, 2H]: the LSTM's [h | c] for transition='lstm', the
    paper's SUMO transition, appendix D: 1 LSTM layer & 1 fully connected layer) and whether the stream's episode
    has started. Weights are a snapshot taken by :meth:`from_model`.
    """

    def __init__(self, n_streams: int, *, view_names: list[str], view_sizes: list[int], latent_dim: int,
                 action_dim: int, transition: str, obs_mean: np.ndarray, obs_std: np.ndarray,
                 encoder: list[tuple[np.ndarray, np.ndarray]],
                 prior: list[tuple[np.ndarray, np.ndarray]] | None = None,
                 gru: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
                 lstm: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None):
        """Build from the arrays of :func:`f2c_core.fast_step.model_arrays` (normally via :meth:`from_model`)."""
        if transition not in ("mlp", "gru", "lstm", "none"):
            raise ValueError(f"transition must be 'mlp', 'gru', 'lstm' or 'none', got {transition!r}")
        if n_streams < 1:
            raise ValueError(f"n_streams must be >= 1, got {n_streams}")
        if transition != "none" and not prior:
            raise ValueError(f"transition={transition!r} needs the prior MLP layers")
        if transition == "gru" and gru is None:
            raise ValueError("transition='gru' needs the GRU cell weights")
        if transition == "lstm" and lstm is None:
            raise ValueError("transition='lstm' needs the LSTM cell weights")
        V, D = len(view_names), int(latent_dim)
        self.n_streams, self.n_views, self.latent_dim, self.action_dim = int(n_streams), V, D, int(action_dim)
        self.view_names, self.view_sizes = list(view_names), [int(s) for s in view_sizes]
        self.d_max = max(self.view_sizes)
        self.transition = transition
        self._obs_mean = np.asarray(obs_mean, _F32).reshape(1, V, self.d_max)
        self._obs_std = np.asarray(obs_std, _F32).reshape(1, V, self.d_max)
        self._encoder = [(np.asarray(w, _F32), np.asarray(b, _F32).reshape(V, 1, -1)) for w, b in encoder]
        self._prior = [(np.asarray(w, _F32), np.asarray(b, _F32)) for w, b in (prior or [])]
        self._gru = None if gru is None or transition != "gru" else tuple(np.asarray(a, _F32) for a in gru)
        self._lstm = None if lstm is None or transition != "lstm" else tuple(np.asarray(a, _F32) for a in lstm)
        H = 0
        if self._gru is not None:
            H = self._gru[1].shape[1]
        elif self._lstm is not None:
            H = 2 * self._lstm[1].shape[1]                               # [h | c]
        self._mean = np.zeros((n_streams, D), _F32)
        self._logvar = np.zeros((n_streams, D), _F32)
        self._hidden = np.zeros((n_streams, H), _F32)
        self._started = np.zeros(n_streams, bool)
        self.clamp_hits = np.zeros(n_streams, np.int64)
        """Per stream: ticks whose fused mean reached +-MEAN_LIMIT in some dimension (never reset)."""

    @classmethod
    def from_model(cls, model: MVSSM, n_streams: int) -> BatchBeliefFilter:
        """Snapshot ``model``'s encoders r^v, prior r^0 and normalisation for ``n_streams`` streams."""
        return cls(n_streams, **model_arrays(model))

    # ------------------------------------------------------------------ state
    def reset(self, rows: Any = None) -> None:
        """Start new episodes in ``rows`` (None: every stream): their next step uses the N(0, I) prior."""
        rows = slice(None) if rows is None else rows
        self._started[rows] = False
        self._mean[rows] = 0.0
        self._logvar[rows] = 0.0
        self._hidden[rows] = 0.0

    @property
    def mean(self) -> np.ndarray:
        """Belief means [N, D] (a copy)."""
        return self._mean.copy()

    @property
    def logvar(self) -> np.ndarray:
        """Belief log-variances [N, D] (a copy)."""
        return self._logvar.copy()

    # ------------------------------------------------------------------ one tick
    def step(self, prev_action: np.ndarray, vec: np.ndarray, mask: np.ndarray | None = None,
             rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One filter tick (Eq. 11) for the streams ``rows`` (None: all N, in order).

        prev_action: a_{t-1} [n, A] (ignored for streams at their first step and for transition='none').
        vec: raw padded views [n, V, d_max]. mask: [n, V] bool/float in spec order, 1 = view present;
        None = all present. Returns new arrays (mean [n, D], logvar [n, D]).
        """
        idx = np.arange(self.n_streams) if rows is None else np.asarray(rows)
        n, V, D = len(idx), self.n_views, self.latent_dim
        m = np.ones((n, V), _F32) if mask is None else np.asarray(mask, _F32).reshape(n, V)

        # r^v: normalise, then the stacked per-view MLPs over [V, n, .]
        h = ((np.asarray(vec, _F32).reshape(n, V, self.d_max) - self._obs_mean) / self._obs_std).transpose(1, 0, 2)
        last = len(self._encoder) - 1
        for i, (w, b) in enumerate(self._encoder):
            h = np.matmul(h, w) + b
            if i < last:
                np.maximum(h, 0.0, out=h)
        mu_v, prec_v = h[..., :D], np.exp(-np.clip(h[..., D:], LOGVAR_MIN, LOGVAR_MAX))   # [V, n, D]

        # r^0: the transition prior on (s_{t-1}, a_{t-1}); N(0, I) for streams at their first step
        started = self._started[idx]
        mu_0, prec_0 = np.zeros((n, D), _F32), np.ones((n, D), _F32)
        if self._prior and started.any():
            s = np.flatnonzero(started)
            x = np.concatenate([self._mean[idx[s]], np.asarray(prev_action, _F32).reshape(n, -1)[s]], 1)
            if self._gru is not None:
                x = self._gru_cell(x, idx[s])
            elif self._lstm is not None:
                x = self._lstm_cell(x, idx[s])
            for i, (w, b) in enumerate(self._prior):
                x = x @ w + b
                if i < len(self._prior) - 1:
                    np.maximum(x, 0.0, out=x)
            mu_0[s], prec_0[s] = x[:, :D], np.exp(-np.clip(x[:, D:], LOGVAR_MIN, LOGVAR_MAX))

        # Eq. 11 over the prior and the available views
        mt = m.T[:, :, None]                                              # [V, n, 1]
        prec = prec_0 + (mt * prec_v).sum(0) + _F32(EPS)
        mean = np.clip((mu_0 * prec_0 + (mt * mu_v * prec_v).sum(0)) / prec, -MEAN_LIMIT, MEAN_LIMIT)
        self.clamp_hits[idx] += np.abs(mean).max(axis=1) >= MEAN_LIMIT
        logvar = -np.log(prec)
        self._mean[idx], self._logvar[idx] = mean, logvar
        self._started[idx] = True
        return mean.astype(_F32, copy=False), logvar.astype(_F32, copy=False)

    def _gru_cell(self, x: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """h <- GRUCell([s_{t-1}, a_{t-1}], h) for ``rows`` (PyTorch gate order r, z, n); returns the new h."""
        w_ih, w_hh, b_ih, b_hh = self._gru
        H = w_hh.shape[1]
        h = self._hidden[rows]
        gi, gh = x @ w_ih.T + b_ih, h @ w_hh.T + b_hh
        r = _sigmoid(gi[:, :H] + gh[:, :H])
        z = _sigmoid(gi[:, H:2 * H] + gh[:, H:2 * H])
        c = np.tanh(gi[:, 2 * H:] + r * gh[:, 2 * H:])
        h = (c + z * (h - c)).astype(_F32)
        self._hidden[rows] = h
        return h

    def _lstm_cell(self, x: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """(h, c) <- LSTMCell([s_{t-1}, a_{t-1}], (h, c)) for ``rows`` (PyTorch gate order i, f, g, o); returns the
        new h (the input of the FC head)."""
        w_ih, w_hh, b_ih, b_hh = self._lstm
        H = w_hh.shape[1]
        state = self._hidden[rows]
        h, c = state[:, :H], state[:, H:]
        gates = x @ w_ih.T + b_ih + (h @ w_hh.T + b_hh)
        i, f = _sigmoid(gates[:, :H]), _sigmoid(gates[:, H:2 * H])
        g, o = np.tanh(gates[:, 2 * H:3 * H]), _sigmoid(gates[:, 3 * H:])
        c = (f * c + i * g).astype(_F32)
        h = (o * np.tanh(c)).astype(_F32)
        self._hidden[rows, :H], self._hidden[rows, H:] = h, c
        return h

"""Acting-time fast path for ONE belief step at batch 1: :class:`NumpyBeliefFilter`.

At acting time the belief node runs :meth:`f2c_core.mvssm.MVSSM.step` once per control tick for a single
stream. Every layer is tiny (batch 1, width 64), so torch's eager per-op dispatch dominates. This module
copies a trained model's weights into float32 numpy arrays once and runs the same math, Eq. 11 of the
paper, with preallocated buffers and in-place ops:

    p(s_t | o_t, s_{t-1}, a_{t-1}) = N(mu_t, sigma_t^2),
    1 / sigma_t^2 = 1 / (sigma_t^0)^2 + sum_{v available} 1 / (sigma_t^v)^2 (+ EPS),
    mu_t = sigma_t^2 (mu_t^0 / (sigma_t^0)^2 + sum_{v available} mu_t^v / (sigma_t^v)^2),

where (mu^v, sigma^v) come from the per-view encoders r^v and (mu^0, sigma^0) from the transition prior
r^0(s_t | s_{t-1}, a_{t-1}) (N(0, I) at the first step of an episode and always for transition='none').

Exactness: the results equal ``MVSSM.step`` up to float32 rounding (summation order); the tests check
atol 1e-5 over episodes. The rewrites used, all exact in real arithmetic, are:

* every bias is folded into its weight matrix as an extra input row fed a constant 1, so a layer is one
  matmul (+ one in-place ReLU);
* the log-variance columns of the last encoder / prior layer are negated in the weights, so the layer
  yields ``-logvar`` directly; clamping it to ``[-LOGVAR_MAX, -LOGVAR_MIN]`` and ``exp`` give the precision
  (negation is exact in floating point, so the clamp matches :func:`f2c_core.gaussian.clamp_logvar`);
* the prior joins the views as one more expert row whose mask is always 1, and both Eq. 11 sums
  (precisions and precision-weighted means) are ONE ``mask @ [prec * mu | prec]`` product;
* the GRU prior (``torch.nn.GRUCell``, gate order r, z, n) computes all gate pre-activations in one
  matmul over ``[s_{t-1}, a_{t-1}, h, 1]``; the sigmoid is ``0.5 + 0.5 tanh(x / 2)`` with the 1/2 folded
  into the r, z weights (exact: a power of two), so no overflow warning can arise;
* the LSTM prior (``torch.nn.LSTMCell``, gate order i, f, g, o; the paper's SUMO transition, appendix D: 1 LSTM
  layer & 1 fully connected layer) likewise computes its gate pre-activations in one matmul over
  ``[s_{t-1}, a_{t-1}, h, 1]``, with the columns reordered to [i, f, o | g] and the 1/2 folded into i, f, o, so
  ONE in-place tanh over all 4H gates gives the tanh gate and (after x 0.5 + 0.5) the three sigmoid gates.

Image views are not supported here (the torch path handles them).

Measured alternatives for the stacked per-view layers ``[V, 1, d] x [V, d, h]``
(``python bench/bench_belief_step.py --layer-variants``, 1 thread): the stacked ``np.matmul`` beat
``np.einsum`` (2-3x slower at V = 5 and V = 50) and one block-diagonal ``[1, V d] x [V d, V h]`` product
(2-3x slower already at V = 5, with memory quadratic in V), so the stacked matmul is kept.

Precision: always float32, whatever ``MVSSM.set_precision`` chose for the torch encoders (bf16 there
gives torch results that differ from this path at the bf16 rounding level).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .gaussian import EPS, LOGVAR_MAX, LOGVAR_MIN, MEAN_LIMIT

if TYPE_CHECKING:
    from .mvssm import MVSSM

__all__ = ["NumpyBeliefFilter", "model_arrays"]

_F32 = np.float32
# the clip ufunc itself skips np.clip's Python-level argument handling (about 2 us per call at this size)
_clip = getattr(getattr(np, "_core", None), "umath", None)
_clip = getattr(_clip, "clip", np.clip)


def _np(t: Any) -> np.ndarray:
    """A torch tensor (or array) -> a float32 numpy copy."""
    if hasattr(t, "detach"):
        t = t.detach().cpu().numpy()
    return np.array(t, dtype=_F32, copy=True)


def _linear_layers(seq: Any, what: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(W [in, out], b [out]) of an ``nn.Sequential`` of Linear layers with ReLU between them (nets.mlp)."""
    from torch import nn

    mods = list(seq)
    layers: list[tuple[np.ndarray, np.ndarray]] = []
    for i, m in enumerate(mods):
        if isinstance(m, nn.Linear):
            if i % 2 != 0:
                raise NotImplementedError(f"{what}: expected Linear/ReLU alternation, got {seq}")
            b = _np(m.bias) if m.bias is not None else np.zeros(m.out_features, _F32)
            layers.append((_np(m.weight).T, b))
        elif not (isinstance(m, nn.ReLU) and i % 2 == 1 and i < len(mods) - 1):
            raise NotImplementedError(f"{what}: only Linear layers with ReLU between them are supported, "
                                      f"got {m!r} at position {i}")
    return layers


def _augment(w: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Stack the bias under the weights: x_aug @ W_aug = x @ W + b with x_aug = [x, 1]. Works on [..., in, out]."""
    return np.ascontiguousarray(np.concatenate([w, b.reshape(*w.shape[:-2], 1, w.shape[-1])], axis=-2),
                                dtype=_F32)


def model_arrays(model: MVSSM) -> dict[str, Any]:
    """The float32 numpy snapshot of ``model``'s belief-step weights (per-view encoders r^v, transition prior
    r^0, normalisation): the keyword arguments of :class:`NumpyBeliefFilter` and
    :class:`f2c_core.batch_filter.BatchBeliefFilter`. Vector views only."""
    if model.image_views:
        names = ", ".join(repr(v.name) for v in model.image_views)
        raise NotImplementedError(f"the numpy belief filters support vector views only; the model has image "
                                  f"view(s) {names}: use the torch path MVSSM.step for them")
    if not model.vector_views:
        raise ValueError("the model has no vector views")
    enc = model.view_encoder
    cfg = model.cfg
    prior = gru = lstm = None
    if cfg.transition in ("mlp", "gru", "lstm"):
        prior = _linear_layers(model.transition_prior, "transition_prior")
    if cfg.transition in ("gru", "lstm"):
        cell = model.transition_rnn
        G = cell.weight_ih.shape[0]                    # 3H (GRU) or 4H (LSTM) gate rows
        b_ih = _np(cell.bias_ih) if cell.bias_ih is not None else np.zeros(G, _F32)
        b_hh = _np(cell.bias_hh) if cell.bias_hh is not None else np.zeros(G, _F32)
        weights = (_np(cell.weight_ih), _np(cell.weight_hh), b_ih, b_hh)
        if cfg.transition == "gru":
            gru = weights
        else:
            lstm = weights
    return dict(view_names=[v.name for v in model.vector_views], view_sizes=list(model.vec_sizes),
                latent_dim=cfg.latent_dim, action_dim=model.action_dim, transition=cfg.transition,
                obs_mean=_np(model.obs_mean), obs_std=_np(model.obs_std),
                encoder=[(_np(w), _np(b)) for w, b in zip(enc.weights, enc.biases)], prior=prior, gru=gru,
                lstm=lstm)


class NumpyBeliefFilter:
    """One-stream (batch 1) belief filter running :meth:`MVSSM.step`'s math (Eq. 11) in numpy float32.

    State: the belief mean [D] and log-variance [D] over s_{t-1}, the recurrent state of the prior (the GRU's h
    for transition='gru', the LSTM's h and c for transition='lstm') and whether the episode has started (the first
    step after :meth:`reset` uses the N(0, I) prior, as ``MVSSM.step(belief=None, ...)``).

    The weights are a snapshot taken by :meth:`from_model`; build a new filter after the model changes.
    Not thread-safe: one instance per stream.
    """

    def __init__(self, *, view_names: list[str], view_sizes: list[int], latent_dim: int, action_dim: int,
                 transition: str, obs_mean: np.ndarray, obs_std: np.ndarray,
                 encoder: list[tuple[np.ndarray, np.ndarray]],
                 prior: list[tuple[np.ndarray, np.ndarray]] | None = None,
                 gru: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
                 lstm: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None):
        """Build from plain arrays; normally called by :meth:`from_model`.

        encoder: per layer (W [V, in, out], b [V, 1, out]) as in ``ViewMLP``; prior: per layer (W [in, out],
        b [out]) of the prior MLP (transition 'mlp' or the head after the GRU / LSTM); gru: (weight_ih [3H, D+A],
        weight_hh [3H, H], bias_ih [3H], bias_hh [3H]) as in ``torch.nn.GRUCell``; lstm: (weight_ih [4H, D+A],
        weight_hh [4H, H], bias_ih [4H], bias_hh [4H]) as in ``torch.nn.LSTMCell``.
        """
        if transition not in ("mlp", "gru", "lstm", "none"):
            raise ValueError(f"transition must be 'mlp', 'gru', 'lstm' or 'none', got {transition!r}")
        V = len(view_names)
        D, A = int(latent_dim), int(action_dim)
        d_max = max(view_sizes)
        self.view_names = list(view_names)
        self.view_sizes = [int(s) for s in view_sizes]
        self.n_views, self.d_max, self.latent_dim, self.action_dim = V, d_max, D, A
        self.transition = transition

        # ---- normalisation (MVSSM.normalize: (vec - obs_mean) / obs_std)
        self._obs_mean = np.ascontiguousarray(obs_mean, dtype=_F32).reshape(V, d_max)
        self._obs_std = np.ascontiguousarray(obs_std, dtype=_F32).reshape(V, d_max)

        # ---- experts: rows 0..V-1 are the views r^v, row V the prior r^0. The networks write [mu | -logvar]
        # into _raw; _transform turns a row into [prec * mu | prec] in _experts, which the fusion sums.
        self._raw = np.zeros((V + 1, 2 * D), _F32)
        self._experts = np.zeros((V + 1, 2 * D), _F32)
        self._mask = np.ones(V + 1, _F32)            # row V (the prior) always 1
        self._sums = np.zeros(2 * D, _F32)           # [sum prec * mu | sum prec]

        # ---- per-view encoders: stacked layers over [V, 1, in + 1] buffers whose last entry is 1
        self._enc_w: list[np.ndarray] = []
        self._enc_in: list[np.ndarray] = []          # input buffer of each layer
        self._enc_out: list[np.ndarray] = []         # where each layer's matmul writes
        n_enc = len(encoder)
        for i, (w, b) in enumerate(encoder):
            w, b = np.asarray(w, _F32), np.asarray(b, _F32)
            if w.shape[0] != V or (i == 0 and w.shape[1] != d_max):
                raise ValueError(f"encoder layer {i}: weight shape {w.shape} does not fit V={V}, d_max={d_max}")
            wa = _augment(w, b)
            if i == n_enc - 1:
                if wa.shape[-1] != 2 * D:
                    raise ValueError(f"last encoder layer has {wa.shape[-1]} outputs, expected 2 * D = {2 * D}")
                wa[..., D:] *= -1.0
            self._enc_w.append(wa)
            buf = np.ones((V, 1, wa.shape[1]), _F32)
            self._enc_in.append(buf)
            if i > 0:
                self._enc_out.append(buf[..., :-1])
        self._enc_out.append(self._raw[:V].reshape(V, 1, 2 * D))
        self._x_norm = self._enc_in[0][:, 0, :d_max]        # [V, d_max] view, normalised observation

        # ---- transition prior
        self._prior_w: list[np.ndarray] = []
        self._prior_in: list[np.ndarray] = []
        self._prior_out: list[np.ndarray] = []
        self._gru_w: np.ndarray | None = None
        self._gru_g: np.ndarray | None = None
        self._gru_tmp: np.ndarray | None = None
        self._lstm_w: np.ndarray | None = None
        self._h: np.ndarray | None = None
        self._c: np.ndarray | None = None               # the LSTM cell state (transition='lstm')
        self._cell: Any = None                          # the recurrent cell's in-place update (GRU or LSTM)
        self._action: np.ndarray | None = None
        if transition == "none":
            self._mean_buf = np.zeros(D, _F32)
        else:
            if not prior:
                raise ValueError(f"transition={transition!r} needs the prior MLP layers")
            if transition == "mlp":
                # input buffer [s_{t-1} (D), a_{t-1} (A), 1]; the belief mean lives in its first D entries
                head_in = np.ones(D + A + 1, _F32)
                self._mean_buf = head_in[:D]
                self._action = head_in[D:D + A]
            elif transition == "gru":
                if gru is None:
                    raise ValueError("transition='gru' needs the GRU cell weights")
                w_ih, w_hh, b_ih, b_hh = (np.asarray(a, _F32) for a in gru)
                H = w_hh.shape[1]
                if w_ih.shape != (3 * H, D + A) or w_hh.shape != (3 * H, H):
                    raise ValueError(f"GRU weights {w_ih.shape}, {w_hh.shape} do not fit D+A={D + A}, H={H}")
                n_in = D + A
                # u = [s_{t-1}, a_{t-1}, h, 1]; g = u @ M = [rz pre-activations / 2 | i_n | h_n]
                M = np.zeros((n_in + H + 1, 4 * H), _F32)
                M[:n_in, :2 * H] = 0.5 * w_ih[:2 * H].T
                M[n_in:n_in + H, :2 * H] = 0.5 * w_hh[:2 * H].T
                M[-1, :2 * H] = 0.5 * (b_ih[:2 * H] + b_hh[:2 * H])
                M[:n_in, 2 * H:3 * H] = w_ih[2 * H:].T
                M[-1, 2 * H:3 * H] = b_ih[2 * H:]
                M[n_in:n_in + H, 3 * H:] = w_hh[2 * H:].T
                M[-1, 3 * H:] = b_hh[2 * H:]
                u = np.ones(n_in + H + 1, _F32)
                u[n_in:n_in + H] = 0.0
                self._gru_w = M
                self._gru_u = u
                self._gru_g = np.zeros(4 * H, _F32)
                self._gru_tmp = np.zeros(H, _F32)
                self._mean_buf = u[:D]
                self._action = u[D:n_in]
                self._h = u[n_in:n_in + H]
                head_in = u[n_in:]                      # [h, 1]
                self._cell = self._gru_cell
            else:
                if lstm is None:
                    raise ValueError("transition='lstm' needs the LSTM cell weights")
                w_ih, w_hh, b_ih, b_hh = (np.asarray(a, _F32) for a in lstm)
                H = w_hh.shape[1]
                if w_ih.shape != (4 * H, D + A) or w_hh.shape != (4 * H, H):
                    raise ValueError(f"LSTM weights {w_ih.shape}, {w_hh.shape} do not fit D+A={D + A}, H={H}")
                n_in = D + A
                # torch's gate rows i, f, g, o -> columns [i, f, o | g]; the sigmoid gates' columns halved
                # (sigmoid(x) = 0.5 + 0.5 tanh(x / 2)). u = [s_{t-1}, a_{t-1}, h, 1]; g = u @ M
                perm = np.concatenate([np.arange(0, 2 * H), np.arange(3 * H, 4 * H), np.arange(2 * H, 3 * H)])
                scale = np.ones(4 * H, _F32)
                scale[:3 * H] = 0.5
                M = np.empty((n_in + H + 1, 4 * H), _F32)
                M[:n_in] = w_ih[perm].T * scale
                M[n_in:n_in + H] = w_hh[perm].T * scale
                M[-1] = (b_ih + b_hh)[perm] * scale
                u = np.ones(n_in + H + 1, _F32)
                u[n_in:n_in + H] = 0.0
                self._lstm_w = M
                self._lstm_u = u
                self._lstm_g = np.zeros(4 * H, _F32)
                self._lstm_tmp = np.zeros(H, _F32)
                g = self._lstm_g
                self._lstm_views = (g[:3 * H], g[:H], g[H:2 * H], g[2 * H:3 * H], g[3 * H:])
                self._c = np.zeros(H, _F32)
                self._mean_buf = u[:D]
                self._action = u[D:n_in]
                self._h = u[n_in:n_in + H]
                head_in = u[n_in:]                      # [h, 1]
                self._cell = self._lstm_cell
            n_pr = len(prior)
            for i, (w, b) in enumerate(prior):
                wa = _augment(np.asarray(w, _F32), np.asarray(b, _F32))
                if i == n_pr - 1:
                    if wa.shape[-1] != 2 * D:
                        raise ValueError(f"last prior layer has {wa.shape[-1]} outputs, expected {2 * D}")
                    wa[:, D:] *= -1.0
                if wa.shape[0] != head_in.shape[0] and i == 0:
                    raise ValueError(f"prior input size {wa.shape[0] - 1} does not fit {head_in.shape[0] - 1}")
                self._prior_w.append(wa)
                buf = head_in if i == 0 else np.ones(wa.shape[0], _F32)
                self._prior_in.append(buf)
                if i > 0:
                    self._prior_out.append(buf[:-1])
            self._prior_out.append(self._raw[V])

        self._logvar_buf = np.zeros(D, _F32)
        # precomputed views and per-layer programs (x, W, out, relu buffer or None) for the hot path
        E, R = self._experts, self._raw
        self._e_mu, self._e_nlv, self._prior_row = E[:, :D], E[:, D:], R[V]
        self._r_mu, self._r_nlv = R[:, :D], R[:, D:]
        # per-row views for encode_view / the prior: (raw mu, raw -logvar, expert mu, expert prec)
        self._rows = [(R[i, :D], R[i, D:], E[i, :D], E[i, D:]) for i in range(V + 1)]
        self._sum_mu, self._sum_prec = self._sums[:D], self._sums[D:]
        self._view_mask = self._mask[:V]
        self._enc_prog = [(self._enc_in[i], w, self._enc_out[i],
                           self._enc_in[i + 1] if i + 1 < len(self._enc_w) else None)
                          for i, w in enumerate(self._enc_w)]
        # the same layers for ONE view v (2-D slices of the stacked buffers), for encode_view
        self._enc_view_prog = [[(x[v], w[v], out[v], None if act is None else act[v])
                                for x, w, out, act in self._enc_prog] for v in range(V)]
        # (normalised slot, mean, std, padding slot, what the padding normalises to: (0 - mean) / std)
        self._view_norm = [(self._x_norm[v, :d], self._obs_mean[v, :d], self._obs_std[v, :d], self._x_norm[v, d:],
                            -self._obs_mean[v, d:] / self._obs_std[v, d:]) for v, d in enumerate(self.view_sizes)]
        self._prior_ready = False                      # the prior row holds r^0(. | current belief, _action)
        self._prior_prog = [(self._prior_in[i], w, self._prior_out[i],
                             self._prior_in[i + 1] if i + 1 < len(self._prior_w) else None)
                            for i, w in enumerate(self._prior_w)]
        if self._gru_g is not None:
            g, H = self._gru_g, self._gru_g.shape[0] // 4
            self._gru_views = (g[:2 * H], g[:H], g[H:2 * H], g[2 * H:3 * H], g[3 * H:])
        # read-only views handed out by step() / the properties
        self._mean_ro = self._mean_buf.view()
        self._mean_ro.flags.writeable = False
        self._logvar_ro = self._logvar_buf.view()
        self._logvar_ro.flags.writeable = False
        # pack() buffers
        self._pack_vec = np.zeros((V, d_max), _F32)
        self._pack_mask = np.zeros(V, bool)
        self._pack_present = [False] * V
        self._pack_slots = [(i, n, self._pack_vec[i, :d]) for i, (n, d) in enumerate(zip(self.view_names,
                                                                                          self.view_sizes))]
        self._started = False
        self.clamp_hits = 0
        """Ticks (since construction; :meth:`reset` keeps it) whose fused mean reached +-MEAN_LIMIT in some
        dimension: the clamp of gaussian.py hid a diverging belief there."""
        self._lo, self._hi = _F32(-LOGVAR_MAX), _F32(-LOGVAR_MIN)  # bounds on -logvar
        self._mean_lo, self._mean_hi = _F32(-MEAN_LIMIT), _F32(MEAN_LIMIT)
        self._eps = _F32(EPS)
        self._zero = np.zeros((), _F32)
        self._half = np.full((), 0.5, _F32)
        self.reset()

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_model(cls, model: MVSSM) -> NumpyBeliefFilter:
        """Snapshot ``model``'s encoders r^v, prior r^0 and normalisation into a numpy filter (Eq. 11).

        Raises NotImplementedError when the model has image views (use the torch ``MVSSM.step`` then).
        """
        return cls(**model_arrays(model))

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Start a new episode: the next :meth:`step` uses the N(0, I) prior; mean/logvar read 0 until then."""
        self._started = False
        self._prior_ready = False
        self._mean_buf[:] = 0.0
        self._logvar_buf[:] = 0.0
        if self._h is not None:
            self._h[:] = 0.0
        if self._c is not None:
            self._c[:] = 0.0

    def snapshot(self) -> tuple:
        """The belief state (mean, logvar, recurrent state, started) as copies, for :meth:`restore`."""
        return (self._mean_buf.copy(), self._logvar_buf.copy(), None if self._h is None else self._h.copy(),
                None if self._c is None else self._c.copy(), self._started)

    def restore(self, state: tuple) -> None:
        """Go back to a :meth:`snapshot`: the next step continues from that belief (re-filtering)."""
        mean, logvar, h, c, started = state
        self._mean_buf[:] = mean
        self._logvar_buf[:] = logvar
        if h is not None:
            self._h[:] = h
        if c is not None:
            self._c[:] = c
        self._started = started
        self._prior_ready = False

    @property
    def started(self) -> bool:
        """Whether a step has run since the last :meth:`reset`."""
        return self._started

    @property
    def mean(self) -> np.ndarray:
        """Belief mean [D]: a READ-ONLY VIEW of the internal buffer, overwritten by the next step/reset."""
        return self._mean_ro

    @property
    def logvar(self) -> np.ndarray:
        """Belief log-variance [D]: a READ-ONLY VIEW of the internal buffer, overwritten by the next step."""
        return self._logvar_ro

    @property
    def hidden(self) -> np.ndarray | None:
        """The recurrent state of the prior (a copy), laid out as ``MVSSM``'s ``Belief.hidden``: the GRU's h [H]
        for transition='gru', the LSTM's [h | c] [2H] for transition='lstm'; else None."""
        if self._c is not None:
            return np.concatenate([self._h, self._c])
        return None if self._h is None else self._h.copy()

    # ------------------------------------------------------------------ inputs
    def pack(self, views: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """Raw per-view arrays -> (vec [V, d_max], mask [V] bool), like ``MVSSM.pack_views`` for one stream.

        A view absent from ``views`` (or None) is zero-filled and masked out; keys that are not views of
        the model are ignored (as in ``MVSSM.pack_views``). Both returned arrays are the filter's own
        buffers, refilled in place by the next call: pass them straight to :meth:`step`.
        """
        present = self._pack_present
        for i, name, row in self._pack_slots:
            x = views.get(name)
            if x is None:
                row.fill(0.0)
                present[i] = False
            else:
                x = np.asarray(x, dtype=_F32)
                if x.size != row.shape[0]:
                    raise ValueError(f"view {name!r}: expected {row.shape[0]} values, got shape {x.shape}")
                row[:] = x.reshape(-1)
                present[i] = True
        vec, mask = self._pack_vec, self._pack_mask
        mask[:] = present
        return vec, mask

    # ------------------------------------------------------------------ one tick
    def step(self, prev_action: np.ndarray, vec: np.ndarray, mask: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """One filter tick (Eq. 11): fuse r^0(. | s_{t-1}, a_{t-1}) with the available views r^v.

        prev_action: a_{t-1} [A] (ignored at the first step after :meth:`reset` and for transition='none').
        vec: raw padded views [V, d_max] (e.g. from :meth:`pack`). mask: [V] bool/float in spec order,
        1 = view present; None = all present.
        Returns (mean [D], logvar [D]) as READ-ONLY VIEWS of internal buffers, overwritten by the next
        step: ``.copy()`` them to keep a history.
        """
        mm, relu, zero = np.matmul, np.maximum, self._zero
        # mask (the last entry, the prior's, stays 1)
        if mask is None:
            self._view_mask.fill(1.0)
        else:
            self._view_mask[:] = mask

        # r^v: normalise (MVSSM.normalize), then the stacked per-view MLPs -> [mu_v | -logvar_v]
        xn = self._x_norm
        np.subtract(vec, self._obs_mean, out=xn)
        np.divide(xn, self._obs_std, out=xn)
        for x, w, out, act in self._enc_prog:
            mm(x, w, out)
            if act is not None:
                relu(act, zero, out=act)

        # r^0 -> [mu_0 | -logvar_0]; N(0, I) at an episode start and for transition='none'
        self._run_prior(prev_action)

        # Eq. 11 over the prior and the available views
        nlv = self._e_nlv
        _clip(self._r_nlv, self._lo, self._hi, out=nlv)    # -clamp_logvar(logvar)
        np.exp(nlv, out=nlv)                               # precisions 1 / sigma^2
        np.multiply(self._r_mu, nlv, out=self._e_mu)       # mu / sigma^2
        return self._fuse()

    def _run_prior(self, prev_action: np.ndarray) -> None:
        """The prior's raw row r^0(. | s_{t-1}, a_{t-1}) (zeros = N(0, I) before the first step / without one)."""
        self._prior_ready = False
        if self._started and self._prior_prog:
            self._action[:] = prev_action
            if self._cell is not None:
                self._cell()
            dot, relu, zero = np.dot, np.maximum, self._zero
            for x, w, out, act in self._prior_prog:
                dot(x, w, out)
                if act is not None:
                    relu(act, zero, out=act)
        else:
            self._prior_row.fill(0.0)

    def _transform(self, i: int) -> None:
        """Expert row i from its raw row: [mu | -logvar] -> [mu / sigma^2 | 1 / sigma^2] (clamped logvar)."""
        r_mu, r_nlv, e_mu, e_prec = self._rows[i]
        _clip(r_nlv, self._lo, self._hi, out=e_prec)
        np.exp(e_prec, out=e_prec)
        np.multiply(r_mu, e_prec, out=e_mu)

    def _fuse(self) -> tuple[np.ndarray, np.ndarray]:
        np.dot(self._mask, self._experts, self._sums)      # masked sums [sum mu / sigma^2 | sum 1 / sigma^2]
        prec = self._sum_prec
        np.add(prec, self._eps, out=prec)
        np.divide(self._sum_mu, prec, out=self._mean_buf)
        _clip(self._mean_buf, self._mean_lo, self._mean_hi, out=self._mean_buf)   # +-MEAN_LIMIT (gaussian.py)
        if self._mean_buf.max() >= self._mean_hi or self._mean_buf.min() <= self._mean_lo:
            self.clamp_hits += 1
        lv = self._logvar_buf
        np.log(prec, out=lv)
        np.negative(lv, out=lv)
        self._started = True
        return self._mean_ro, self._logvar_ro

    # ------------------------------------------------------------------ the same tick, spread over arrivals
    def encode_view(self, i: int, x: np.ndarray) -> None:
        """Run view ``i``'s encoder r^v on its raw values ``x`` [size] now, ahead of the tick: a node calls this
        as each message arrives, so that the tick itself (:meth:`step_encoded`) has only the fusion left. The
        encoding stays until the next ``encode_view(i, ...)`` or :meth:`step` (it does not depend on the
        belief, so :meth:`reset` keeps it)."""
        row, mean, std, pad, pad_value = self._view_norm[i]
        np.subtract(x, mean, out=row)
        np.divide(row, std, out=row)
        if pad.size:
            pad[:] = pad_value
        mm, relu, zero = np.matmul, np.maximum, self._zero
        for xin, w, out, act in self._enc_view_prog[i]:
            mm(xin, w, out)
            if act is not None:
                relu(act, zero, out=act)
        self._transform(i)

    def experts_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Every expert row as a step left them (copies of the raw rows [V + 1, 2D] and the expert rows): the views'
        encodings and, after a step, the prior it fused. A kept tick's experts, for :meth:`set_experts_state`:
        re-filtering fuses them again without encoding its views (two copies instead of two per view)."""
        return self._raw.copy(), self._experts.copy()

    def set_experts_state(self, state: tuple[np.ndarray, np.ndarray], prior_for: np.ndarray | None = None) -> None:
        """Make ``state`` (from :meth:`experts_state`) the expert rows again. ``prior_for``: its prior row is the
        prior of the coming step from the current belief (the filter restored to the belief that step was
        fused from) and this a_{t-1}, so :meth:`step_encoded` fuses it without running the transition; ignored for the
        GRU and LSTM priors, whose step must advance the recurrent state. Bit for bit the state the encodings
        and the prior were computed in."""
        self._raw[...] = state[0]
        self._experts[...] = state[1]
        if prior_for is not None and self._cell is None and self._prior_prog:
            self._action[:] = prior_for
            self._prior_ready = True

    def prior_state_into(self, state: tuple[np.ndarray, np.ndarray]) -> None:
        """Copy the last step's prior row into ``state`` (an :meth:`experts_state`), leaving its view rows."""
        V = self.n_views
        state[0][V] = self._raw[V]
        state[1][V] = self._experts[V]

    def view_state_into(self, state: tuple[np.ndarray, np.ndarray], i: int) -> None:
        """Copy view ``i``'s current encoding into row ``i`` of ``state`` (an :meth:`experts_state`)."""
        state[0][i] = self._raw[i]
        state[1][i] = self._experts[i]

    def prepare_prior(self, prev_action: np.ndarray) -> None:
        """Compute the NEXT step's prior r^0(. | s_{t-1}, a_{t-1}) now, from the current belief and
        ``prev_action`` (a node calls this once the action answering the last tick is known). Only for the MLP
        prior after a step: the GRU and LSTM priors advance their recurrent state, so they run in the step itself."""
        if self._cell is not None or not self._prior_prog or not self._started:
            return
        self._run_prior(prev_action)
        self._transform(self.n_views)
        self._prior_ready = True

    def prepare_step(self, prev_action: np.ndarray) -> None:
        """Compute THIS step's prior r^0(. | s_{t-1}, a_{t-1}) now, for every transition (the GRU / LSTM state
        advances here, once): the next :meth:`step_encoded` with the same ``prev_action`` uses it. Call it
        right before that step, to read :meth:`experts` first (consistency gating picks the mask from them)."""
        if not (self._prior_ready and (self._action == prev_action).all()):
            self._run_prior(prev_action)
            self._transform(self.n_views)
        self._prior_ready = True

    def experts(self) -> tuple[np.ndarray, np.ndarray]:
        """(mu [V + 1, D], precision [V + 1, D]) of the experts Eq. 11 fuses: rows 0..V-1 the views' latest
        encodings (:meth:`encode_view`), row V the prior of :meth:`prepare_step`. Read-only views of the
        filter's buffers (overwritten by the next encoding / step)."""
        mu, prec = self._r_mu.view(), self._e_nlv.view()
        mu.flags.writeable = prec.flags.writeable = False
        return mu, prec

    @property
    def precision(self) -> np.ndarray:
        """The fused precision of the last step, sum of the fused experts' precisions + EPS [D] (read-only view;
        ``exp(-logvar)`` up to float32 rounding)."""
        p = self._sum_prec.view()
        p.flags.writeable = False
        return p

    def step_encoded(self, prev_action: np.ndarray, mask: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` for views already encoded with :meth:`encode_view` (their latest values): equals
        ``step(prev_action, vec, mask)`` with ``vec`` holding those values. Uses the prior of
        :meth:`prepare_prior` when it was computed for this belief and this ``prev_action``."""
        if mask is None:
            self._view_mask.fill(1.0)
        else:
            self._view_mask[:] = mask
        if not (self._prior_ready and (self._action == prev_action).all()):
            self._run_prior(prev_action)
            self._transform(self.n_views)
        self._prior_ready = False
        return self._fuse()

    def _gru_cell(self) -> None:
        """h <- GRUCell([s_{t-1}, a_{t-1}], h) in place (PyTorch gate order r, z, n)."""
        g_rz, r, z, g_in, g_hn = self._gru_views
        np.dot(self._gru_u, self._gru_w, self._gru_g)      # [(rz pre-activations) / 2 | i_n | h_n]
        np.tanh(g_rz, out=g_rz)                            # sigmoid(x) = 0.5 + 0.5 tanh(x / 2)
        np.multiply(g_rz, self._half, out=g_rz)
        np.add(g_rz, self._half, out=g_rz)
        np.multiply(g_hn, r, out=g_hn)                     # n = tanh(i_n + r * (W_hn h + b_hn))
        np.add(g_hn, g_in, out=g_hn)
        np.tanh(g_hn, out=g_hn)
        h, tmp = self._h, self._gru_tmp
        np.subtract(h, g_hn, out=tmp)                      # h' = (1 - z) n + z h = n + z (h - n)
        np.multiply(tmp, z, out=tmp)
        np.add(tmp, g_hn, out=h)

    def _lstm_cell(self) -> None:
        """(h, c) <- LSTMCell([s_{t-1}, a_{t-1}], (h, c)) in place (PyTorch gate order i, f, g, o, held here as
        [i, f, o | g])."""
        g_sig, i, f, o, g_g = self._lstm_views
        g = self._lstm_g
        np.dot(self._lstm_u, self._lstm_w, g)              # [(i, f, o pre-activations) / 2 | g pre-activation]
        np.tanh(g, out=g)                                  # g = tanh(.); sigmoid(x) = 0.5 + 0.5 tanh(x / 2)
        np.multiply(g_sig, self._half, out=g_sig)
        np.add(g_sig, self._half, out=g_sig)
        c, tmp = self._c, self._lstm_tmp
        np.multiply(i, g_g, out=tmp)                       # c' = f c + i g
        np.multiply(c, f, out=c)
        np.add(c, tmp, out=c)
        np.tanh(c, out=tmp)                                # h' = o tanh(c')
        np.multiply(o, tmp, out=self._h)

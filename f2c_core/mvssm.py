"""The multi-view state space model (MV-SSM) of F2C, paper section 4.3-4.4.

Components (names follow the paper):
  ``view_encoder``      r^v(s_t | o_t^v) = N(mu_v, var_v), all vector views in ONE batched MLP
  ``transition_prior``  r^0(s_t | s_{t-1}, a_{t-1}) = N(mu_0, var_0); N(0, I) at t = 0
  joint belief          p(s_t | o_t, s_{t-1}, a_{t-1}): Eq. 11 over the prior and the AVAILABLE views
  ``view_decoder``      q^v(o_t^v | s_t): Gaussian (real views) or Bernoulli (binary views)
  ``critic_f/critic_h`` g(s_{t-1}, a_{t-1}, s_t) = f(s_{t-1}, a_{t-1})^T h(s_t) for InfoNCE (Eq. 9)

Alignment: the prior at step t is ALWAYS fed (s_{t-1}, a_{t-1}), where a_{t-1} is the action taken
after o_{t-1} and before o_t. Callers pass ``prev_action[t] = a_{t-1}``; the same code path
(:meth:`MVSSM.step` / :meth:`MVSSM.filter`) serves training, gym wrappers and the belief node.

Observations enter raw: real views are standardised with train-set statistics stored in the model's
buffers (:meth:`MVSSM.set_normalization`), so a checkpoint is self-contained.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .gaussian import clamp_logvar, fuse, fuse_with_evidence, kl_normal
from .infonce import info_nce
from .nets import ImageDecoder, ImageEncoder, ViewMLP, mlp
from .view_experts import CVIBStats, cvib_from_stats, split_raw, view_evidence_from_raw, view_sums_from_raw
from .views import ViewSpec


def bf16_is_fast() -> bool:
    """True on CPUs whose bfloat16 matmuls beat float32 by far (AMX tiles)."""
    try:
        return bool(torch.cpu._is_amx_tile_supported())
    except AttributeError:
        return False


_CASTS = {"int": int, "float": float, "str": str}


def coerce_fields(cls: type, d: Mapping[str, Any]) -> dict[str, Any]:
    """Cast YAML values to the dataclass field types (YAML 1.1 reads '3e-4' as a string)."""
    types = {f.name: f.type for f in fields(cls)}
    out = dict(d)
    for k, v in d.items():
        cast = _CASTS.get(str(types.get(k)))
        if cast is not None and v is not None and not isinstance(v, cast):
            try:
                out[k] = cast(v)
            except (TypeError, ValueError):
                raise ValueError(f"config field {k!r} must be {types[k]}, got {v!r}") from None
    return out


@dataclass
class ModelConfig:
    """Architecture of the MV-SSM (and of CMC's encoders). Defaults follow paper appendix D (Bipedal)."""

    latent_dim: int = 24
    """D: size of the belief state s_t (24 in Bipedal Walker, 84 in SUMO)."""
    hidden_dim: int = 64
    """Width of every hidden layer."""
    encoder_layers: int = 2
    """Hidden layers of each per-view encoder r^v."""
    decoder_layers: int = 2
    """Hidden layers of each per-view decoder q^v."""
    transition: str = "mlp"
    """Prior r^0: 'mlp' (3 FC layers), 'gru' (GRU cell then FC), 'lstm' (1 LSTM layer & 1 fully connected layer,
    the paper's transition dynamics model for SUMO, appendix D) or 'none' (N(0, I) at every step: MVTCAE, no
    transition)."""
    transition_layers: int = 2
    """Hidden layers of the MLP prior (2 hidden + output = the paper's 3 FC layers)."""
    gru_dim: int = 64
    """Hidden size of the GRU prior (transition='gru')."""
    lstm_dim: int = 64
    """Hidden size of the LSTM prior (transition='lstm'); its recurrent state (h, c) is carried as [h | c], 2 x
    lstm_dim wide."""
    critic_dim: int = 64
    """Embedding size of f and h in the InfoNCE critic g = f^T h (Eq. 9)."""
    decoder_std: float = 1.0
    """Standard deviation of the Gaussian decoders over standardised real views (and images in [0, 1])."""
    image_channels: int = 32
    """Base channel count of the conv encoder/decoder of image views."""

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ModelConfig:
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown model config field(s): {sorted(unknown)}; known: {sorted(names)}")
        return cls(**coerce_fields(cls, d))


def pack_views(views: Sequence[ViewSpec], d_max: int, obs: Mapping[str, Any], batch_shape: Sequence[int] = ()
               ) -> tuple[Tensor, list[Tensor]]:
    """Raw per-view arrays -> (vector views zero-padded to d_max [..., V_vector, d_max], image tensors)."""
    lead = tuple(batch_shape)
    vector = [v for v in views if v.is_vector]
    vec = torch.zeros(*lead, len(vector), d_max)
    for i, v in enumerate(vector):
        x = obs.get(v.name)
        if x is not None:
            vec[..., i, : v.size] = torch.as_tensor(np.asarray(x, dtype=np.float32)).reshape(*lead, v.size)
    images = []
    for v in views:
        if not v.is_vector:
            x = obs.get(v.name)
            images.append(torch.zeros(*lead, *v.shape) if x is None else torch.as_tensor(np.asarray(x)))
    return vec, images


@dataclass
class Belief:
    """The belief over s_t for a batch: N(mean, exp(logvar)), plus the recurrent state of the prior: the GRU state
    h [B, gru_dim] for transition='gru', the LSTM state [h | c] [B, 2 lstm_dim] for transition='lstm'."""

    mean: Tensor
    logvar: Tensor
    hidden: Tensor | None = None


@dataclass
class FilterOutput:
    """What the unrolled filter produced over a window of H steps (time-major)."""

    post_mu: Tensor       # [H, B, D] joint belief (Eq. 11)
    post_logvar: Tensor   # [H, B, D]
    prior_mu: Tensor      # [H, B, D] r^0 (zeros at t = 0)
    prior_logvar: Tensor  # [H, B, D]
    view_mu: Tensor       # [V, H, B, D] r^v, in the views' spec order
    view_logvar: Tensor   # [V, H, B, D]
    samples: Tensor       # [H, B, D] s_t (reparameterised samples, or the means when sample=False)
    cvib_stats: CVIBStats | None = None  # the per-step view sums of the CVIB term, when filter() got target_mask


class MVSSM(nn.Module):
    """Multi-view state space model. See the module docstring for the components."""

    def __init__(self, views: Sequence[ViewSpec], action_dim: int, cfg: ModelConfig | None = None):
        super().__init__()
        cfg = cfg or ModelConfig()
        self.cfg = cfg
        self.views = list(views)
        self.action_dim = int(action_dim)
        D, h = cfg.latent_dim, cfg.hidden_dim
        self.vector_views = [v for v in self.views if v.is_vector]
        self.image_views = [v for v in self.views if not v.is_vector]
        self.vec_sizes = [v.size for v in self.vector_views]
        self.d_max = max(self.vec_sizes, default=0)
        Vv = len(self.vector_views)
        # internal order = vector views then image views; `order[i]` is the spec index of internal view i
        internal = [self.views.index(v) for v in self.vector_views + self.image_views]
        self.register_buffer("order", torch.tensor(internal, dtype=torch.long), persistent=False)
        self.register_buffer("inverse_order", torch.argsort(self.order), persistent=False)
        self._identity_order = internal == list(range(len(self.views)))

        if Vv:
            self.view_encoder = ViewMLP(Vv, [self.d_max] + [h] * cfg.encoder_layers + [2 * D], self.vec_sizes)
            self.view_decoder = ViewMLP(Vv, [D] + [h] * cfg.decoder_layers + [self.d_max])
            dim_mask = torch.zeros(Vv, 1, self.d_max)
            for i, d in enumerate(self.vec_sizes):
                dim_mask[i, 0, :d] = 1.0
            self.register_buffer("dim_mask", dim_mask, persistent=False)
            binary = torch.tensor([v.kind == "binary" for v in self.vector_views]).view(Vv, 1, 1)
            self.register_buffer("is_binary", binary, persistent=False)
            self.register_buffer("obs_mean", torch.zeros(Vv, self.d_max))
            self.register_buffer("obs_std", torch.ones(Vv, self.d_max))
        self.image_encoders = nn.ModuleList(ImageEncoder(v.shape, 2 * D, cfg.image_channels)
                                            for v in self.image_views)
        self.image_decoders = nn.ModuleList(ImageDecoder(v.shape, D, cfg.image_channels)
                                            for v in self.image_views)

        A = self.action_dim
        if cfg.transition == "mlp":
            self.transition_prior = mlp([D + A] + [h] * cfg.transition_layers + [2 * D])
        elif cfg.transition == "gru":
            self.transition_rnn = nn.GRUCell(D + A, cfg.gru_dim)
            self.transition_prior = mlp([cfg.gru_dim, h, 2 * D])
        elif cfg.transition == "lstm":
            # paper appendix D (SUMO): "1 LSTM layer & 1 fully connected layer"
            self.transition_rnn = nn.LSTMCell(D + A, cfg.lstm_dim)
            self.transition_prior = mlp([cfg.lstm_dim, 2 * D])
        elif cfg.transition != "none":
            raise ValueError(f"transition must be 'mlp', 'gru', 'lstm' or 'none', got {cfg.transition!r}")
        self.critic_f = mlp([D + A, h, cfg.critic_dim])
        self.critic_h = mlp([D, h, cfg.critic_dim])
        self.compute_dtype: torch.dtype | None = None

    def set_precision(self, precision: str) -> None:
        """'fp32', or 'bf16': the view encoders, decoders and critic run their matmuls and activations in
        bfloat16 (fast on CPUs with AMX/AVX512-BF16); the belief math (Eq. 11, KLs, likelihoods, the
        InfoNCE softmax) and the master weights stay float32. 'auto' picks bf16 where the CPU has AMX."""
        if precision == "auto":
            precision = "bf16" if bf16_is_fast() else "fp32"
        if precision not in ("fp32", "bf16"):
            raise ValueError(f"precision must be fp32, bf16 or auto, got {precision!r}")
        self.compute_dtype = torch.bfloat16 if precision == "bf16" else None

    # ------------------------------------------------------------------ observations
    @property
    def n_views(self) -> int:
        return len(self.views)

    def set_normalization(self, mean: np.ndarray | Tensor, std: np.ndarray | Tensor) -> None:
        """Set standardisation statistics, padded [V_vector, d_max] (binary views: mean 0, std 1)."""
        self.obs_mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.obs_std.copy_(torch.as_tensor(std, dtype=torch.float32).clamp_min(1e-6))

    def pack_views(self, obs: Mapping[str, Any], batch_shape: Sequence[int] = ()) -> tuple[Tensor, list[Tensor]]:
        """Raw per-view arrays -> (padded vector tensor [..., V_vector, d_max], image tensors).

        A view absent from ``obs`` (or None) is zero-filled; mask it out with the step mask.
        """
        return pack_views(self.views, self.d_max, obs, batch_shape)

    def normalize(self, vec: Tensor) -> Tensor:
        return (vec - self.obs_mean) / self.obs_std

    @staticmethod
    def image_to_float(x: Tensor) -> Tensor:
        return x.float() / 255.0 if x.dtype == torch.uint8 else x.float()

    def _internal_mask(self, mask: Tensor) -> Tensor:
        """mask [..., V] in spec order -> [V, ...] in internal order."""
        if not self._identity_order:
            mask = mask.index_select(-1, self.order)
        return mask.movedim(-1, 0).to(torch.float32)

    def _to_spec_order(self, x: Tensor) -> Tensor:
        return x if self._identity_order else x.index_select(0, self.inverse_order)

    # ------------------------------------------------------------------ r^v
    def encode_views_raw(self, vec: Tensor, images: Sequence[Tensor] = ()) -> Tensor:
        """Per-view encoders r^v(s | o^v), raw: vec [..., V_vec, d_max] raw -> [V, ..., 2D] = (mu, logvar before
        the clamp) in internal order; bfloat16 under ``set_precision('bf16')`` with vector views only, else float32."""
        lead = vec.shape[:-2]
        outs = []
        if self.vector_views:
            x = self.normalize(vec).reshape(-1, len(self.vector_views), self.d_max).transpose(0, 1)
            outs.append(self.view_encoder(x, self.compute_dtype))
        for enc, img in zip(self.image_encoders, images):
            x = self.image_to_float(img).reshape(-1, *img.shape[len(lead):])
            outs.append(enc(x).unsqueeze(0))
        out = torch.cat([o.float() for o in outs], 0) if len(outs) > 1 else outs[0]   # with images: float32
        return out.view(out.shape[0], *lead, 2 * self.cfg.latent_dim)

    def encode_views(self, vec: Tensor, images: Sequence[Tensor] = ()) -> tuple[Tensor, Tensor]:
        """Per-view encoders r^v(s | o^v). vec [..., V_vec, d_max] raw -> (mu, logvar) [V, ..., D] (internal order),
        float32, logvar clamped."""
        mu, logvar, _ = split_raw(self.encode_views_raw(vec, images))
        return mu, logvar

    # ------------------------------------------------------------------ r^0
    def transition(self, s_prev: Tensor, a_prev: Tensor, hidden: Tensor | None = None
                   ) -> tuple[Tensor, Tensor, Tensor | None]:
        """Transition prior r^0(s_t | s_{t-1}, a_{t-1}) -> (mu_0, logvar_0, new recurrent state).

        hidden: the recurrent state after the previous step (None: zeros), h for transition='gru', [h | c] for
        'lstm'; returned advanced by one step (None for 'mlp')."""
        x = torch.cat([s_prev, a_prev], -1)
        kind = self.cfg.transition
        if kind == "gru":
            if hidden is None:
                hidden = x.new_zeros(*x.shape[:-1], self.cfg.gru_dim)
            hidden = self.transition_rnn(x, hidden)
            x = hidden
        elif kind == "lstm":
            H = self.cfg.lstm_dim
            if hidden is None:
                hidden = x.new_zeros(*x.shape[:-1], 2 * H)
            x, c = self.transition_rnn(x, (hidden[..., :H], hidden[..., H:]))
            hidden = torch.cat([x, c], -1)
        mu, logvar = self.transition_prior(x).split(self.cfg.latent_dim, dim=-1)
        return mu, clamp_logvar(logvar), hidden

    # ------------------------------------------------------------------ one tick
    def step(self, belief: Belief | None, prev_action: Tensor, vec: Tensor, images: Sequence[Tensor] = (),
             mask: Tensor | None = None) -> Belief:
        """One filter tick: fuse the prior r^0(. | s_{t-1}, a_{t-1}) with the available views (Eq. 11).

        belief: the belief over s_{t-1} (None at an episode start: the prior is N(0, I)); its MEAN is fed
        to the prior. prev_action: a_{t-1} [B, A]. vec: raw padded vector views [B, V_vec, d_max].
        mask: [B, V] in spec order (1 = view present); None = all present.
        """
        B = vec.shape[0] if self.vector_views else images[0].shape[0]
        D = self.cfg.latent_dim
        if mask is None:
            mask = vec.new_ones(B, self.n_views)
        mu_v, lv_v = self.encode_views(vec, images)
        hidden = None
        if belief is None or self.cfg.transition == "none":
            prior_mu, prior_lv = vec.new_zeros(B, D), vec.new_zeros(B, D)
        else:
            prior_mu, prior_lv, hidden = self.transition(belief.mean, prev_action, belief.hidden)
        mu, logvar = fuse(prior_mu, prior_lv, mu_v, lv_v, self._internal_mask(mask))
        return Belief(mu, logvar, hidden)

    # ------------------------------------------------------------------ unrolled filter (training)
    def filter(self, vec: Tensor, images: Sequence[Tensor], prev_action: Tensor, mask: Tensor,
               sample: bool = True, noise: Tensor | None = None, target_mask: Tensor | None = None) -> FilterOutput:
        """Filter a window of H steps from N(0, I) at its first step.

        vec [H, B, V_vec, d_max] raw; images: [H, B, C, Hi, Wi] each; prev_action [H, B, A] with
        prev_action[t] = a_{t-1}; mask [H, B, V] (spec order). The per-view encoders and their Eq. 11
        evidence run for all H*B steps in one batch; only the prior and the fusion are sequential.
        target_mask [H, B, V] (the views present in the data): also sum, in the same passes over the views, what
        the CVIB term needs (``out.cvib_stats``, read by :meth:`cvib`; f2c_core/view_experts.py).
        """
        H, B = prev_action.shape[:2]
        D = self.cfg.latent_dim
        raw = self.encode_views_raw(vec, images)                      # [V, H, B, 2D]
        stats = None
        if target_mask is None:
            prec_views, weighted_views = view_evidence_from_raw(raw, self._internal_mask(mask))
        else:
            prec_views, weighted_views, stats = view_sums_from_raw(raw, self._internal_mask(mask),
                                                                   self._internal_mask(target_mask))
        if sample and noise is None:
            noise = torch.randn(H, B, D, device=prev_action.device)
        zeros = prev_action.new_zeros(B, D)
        post_mu, post_lv, prior_mu, prior_lv, samples = [], [], [], [], []
        s_prev: Tensor | None = None
        hidden = None
        for t in range(H):
            if t == 0 or self.cfg.transition == "none":
                p_mu, p_lv = zeros, zeros
            else:
                p_mu, p_lv, hidden = self.transition(s_prev, prev_action[t], hidden)
            mu, lv = fuse_with_evidence(p_mu, p_lv, prec_views[t], weighted_views[t])
            s = mu + torch.exp(0.5 * lv) * noise[t] if sample else mu
            post_mu.append(mu)
            post_lv.append(lv)
            prior_mu.append(p_mu)
            prior_lv.append(p_lv)
            samples.append(s)
            s_prev = s
        mu_v, lv_v, _ = split_raw(raw)
        return FilterOutput(torch.stack(post_mu), torch.stack(post_lv), torch.stack(prior_mu),
                            torch.stack(prior_lv), self._to_spec_order(mu_v), self._to_spec_order(lv_v),
                            torch.stack(samples), stats)

    @staticmethod
    def cvib(out: FilterOutput, target_mask: Tensor) -> Tensor:
        """The CVIB sum of Eq. 10 per step: sum_v tm_v KL(p(s_t | o_t, s_{t-1}, a_{t-1}) || r^v(s_t | o_t^v)) over
        the views present in the data (target_mask [H, B, V], spec order) -> [H, B]. From ``out.cvib_stats``
        when the filter computed them (it must have been given the same target_mask), else from the experts."""
        if out.cvib_stats is not None:
            return cvib_from_stats(out.cvib_stats, out.post_mu, out.post_logvar)
        tm = target_mask.to(torch.float32).movedim(-1, 0)
        return (kl_normal(out.post_mu.unsqueeze(0), out.post_logvar.unsqueeze(0), out.view_mu, out.view_logvar)
                * tm).sum(0)

    # ------------------------------------------------------------------ q^v
    def decode(self, s: Tensor) -> tuple[Tensor | None, list[Tensor]]:
        """Decoders q^v(o^v | s): s [N, D] -> (vector outputs [V_vec, N, d_max] in normalised space
        (Gaussian means; Bernoulli logits for binary views), image means [N, C, H, W] each)."""
        vec = self.view_decoder.forward_shared_input(s, self.compute_dtype).float() if self.vector_views else None
        return vec, [dec(s) for dec in self.image_decoders]

    def log_likelihood(self, s: Tensor, vec: Tensor, images: Sequence[Tensor] = ()) -> Tensor:
        """log q^v(o^v | s) per view: s [N, D], raw vec [N, V_vec, d_max] -> [V, N] (spec order)."""
        out_vec, out_img = self.decode(s)
        std = self.cfg.decoder_std
        gauss_const = math.log(std) + 0.5 * math.log(2 * math.pi)
        parts = []
        if out_vec is not None:
            target = self.normalize(vec).transpose(0, 1)                        # [V, N, d_max]
            gauss = -0.5 * ((target - out_vec) / std) ** 2 - gauss_const
            bern = -F.binary_cross_entropy_with_logits(out_vec, vec.transpose(0, 1), reduction="none")
            ll = torch.where(self.is_binary, bern, gauss) * self.dim_mask
            parts.append(ll.sum(-1))
        for dec_out, img in zip(out_img, images):
            target = self.image_to_float(img).reshape(dec_out.shape)
            ll = -0.5 * ((target - dec_out) / std) ** 2 - gauss_const
            parts.append(ll.flatten(1).sum(-1).unsqueeze(0))
        ll = torch.cat(parts, 0) if len(parts) > 1 else parts[0]
        return self._to_spec_order(ll)

    @torch.no_grad()
    def reconstruct(self, s: Tensor) -> dict[str, Tensor]:
        """Decoded views in RAW units: s [N, D] -> name -> [N, *shape] (binary views: probabilities)."""
        out_vec, out_img = self.decode(s)
        res: dict[str, Tensor] = {}
        for i, v in enumerate(self.vector_views):
            y = out_vec[i, :, : v.size]
            if v.kind == "binary":
                res[v.name] = torch.sigmoid(y)
            else:
                res[v.name] = y * self.obs_std[i, : v.size] + self.obs_mean[i, : v.size]
        for v, y in zip(self.image_views, out_img):
            res[v.name] = y.clamp(0, 1)
        return res

    # ------------------------------------------------------------------ critic (Eq. 9)
    def nce(self, s_prev: Tensor, a_prev: Tensor, s: Tensor) -> Tensor:
        """I_NCE (Eq. 9) per step: s_prev, s [T, K, D], a_prev [T, K, A] -> [T] (each <= log K).

        Logits L[t, i, j] = h(s_t^i)^T f(s_{t-1}^j, a_{t-1}^j); the positive pair is j = i.
        """
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.compute_dtype == torch.bfloat16):
            f = self.critic_f(torch.cat([s_prev, a_prev], -1))  # [T, K, E]
            h = self.critic_h(s)                                  # [T, K, E]
        return info_nce(h, f).mean(-1)

"""The per-view expert terms of training as per-step sums over the views, with one hand-written backward.

Two quantities of the MV-SSM loss run over every view at every step ([V, H, B, D] each):

* the views' share of the joint belief (Eq. 11): ``prec = sum_v m_v e_v`` and ``wmu = sum_v m_v e_v mu_v``, with
  ``e_v = 1 / var_v`` and ``m`` the fusion mask;
* the CVIB term of Eq. 10: ``cvib = sum_v tm_v KL(N(q, exp(lq)) || N(mu_v, var_v))`` against the joint belief
  ``N(q, exp(lq))``, over the views present in the data (``tm``).

The CVIB depends on the views only through per-step sums. For ANY reference point r (per step and latent dim),
with ``u_v = mu_v - r`` and ``delta = q - r``:

    sum_v tm_v KL_v = 1/2 sum_d [ A - T lq - T + exp(lq) P + delta^2 P - 2 delta W + C ]            (*)
    T = sum_v tm_v,  A = sum_v tm_v lv_v,  P = sum_v tm_v e_v,  W = sum_v tm_v e_v u_v,  C = sum_v tm_v e_v u_v^2

which is ``(q - mu_v)^2 = (delta - u_v)^2`` summed. This module takes r = wmu / prec (the views' own fused mean,
close to q), so C is a sum of non-negative terms and W vanishes when tm = m: no cancellation in float32.
r is a constant of the expression (*) (detached), so the gradients of (*) are those of the KL sum.

So the whole per-view part of an iteration is: two reading passes over the encoders' raw output
``enc = [mu_v, raw log-variance]`` ([V, ..., 2D], bfloat16 under the ``fast`` preset) in the forward pass,
and ONE pass that reads it and writes its gradient in the backward pass. Left to autograd, the KL and Eq. 11
saved about ten [V, H, B, D] float32 intermediates, read back by one backward kernel that took ~19 ms of a
~110 ms iteration at V = 24 on this memory-bound machine (bench/README.md).

Backward, with ``lv = clamp(raw, LOGVAR_MIN, LOGVAR_MAX)`` and ``c = 1[LOGVAR_MIN <= raw <= LOGVAR_MAX]`` (the
clamp's gradient, as autograd's), given the gradients g_* of the six sums:

    d mu_v  = m_v e_v g_wmu + tm_v e_v (g_W + 2 u_v g_C)
    d raw_v = c (-m_v e_v (g_prec + mu_v g_wmu) + tm_v (g_A - e_v (g_P + u_v g_W + u_v^2 g_C)))

Checked against autograd through the plain formulas in float64 (tests/test_view_experts.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor
from torch.autograd.function import once_differentiable

from .gaussian import EPS, LOGVAR_MAX, LOGVAR_MIN

__all__ = ["CVIBStats", "cvib_from_stats", "split_raw", "view_evidence_from_raw", "view_sums_from_raw"]


def split_raw(enc: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Raw encoder output [..., 2D] -> (mu, clamped logvar, raw logvar), in float32 (float64 stays)."""
    if enc.dtype not in (torch.float32, torch.float64):
        enc = enc.float()
    mu, raw = enc.chunk(2, dim=-1)
    return mu, raw.clamp(LOGVAR_MIN, LOGVAR_MAX), raw


class _ViewSums(torch.autograd.Function):
    """enc [V, ..., 2D], m [V, ...] (fusion mask), tm [V, ...] or None -> prec, wmu (and A, P, W, C, r with tm)."""

    @staticmethod
    def forward(ctx, enc: Tensor, m: Tensor, tm: Tensor | None) -> tuple[Tensor, ...]:  # type: ignore[override]
        # everything flattened to [V, M, .] / [M, .] so that each pass is ONE loop nest (inductor)
        lead = enc.shape[1:-1]
        V, D2 = enc.shape[0], enc.shape[-1]
        enc, m = enc.reshape(V, -1, D2), m.reshape(V, -1, 1)
        mu, lv, _ = split_raw(enc)
        e = torch.exp(-lv)
        me = e * m.to(e.dtype)
        prec, wmu = me.sum(0), (me * mu).sum(0)
        ctx.with_cvib = tm is not None
        ctx.lead = lead
        unflat = lambda x: x.view(*lead, D2 // 2)  # noqa: E731
        if tm is None:
            ctx.save_for_backward(enc, m)
            return unflat(prec), unflat(wmu)
        t = tm.reshape(V, -1, 1).to(e.dtype)
        r = wmu / (prec + EPS)                       # the reference point of (*): a constant
        u = mu - r
        te = t * e
        A, P = (t * lv).sum(0), te.sum(0)
        W, C = (te * u).sum(0), (te * u * u).sum(0)
        ctx.save_for_backward(enc, m, t, r)
        ctx.mark_non_differentiable(r)
        return unflat(prec), unflat(wmu), unflat(A), unflat(P), unflat(W), unflat(C), unflat(r)

    @staticmethod
    @once_differentiable
    def backward(ctx, g_prec: Tensor, g_wmu: Tensor, *g_cvib: Tensor) -> tuple[Tensor, None, None]:  # type: ignore[override]
        if ctx.with_cvib:
            enc, m, t, r = ctx.saved_tensors
        else:
            enc, m = ctx.saved_tensors
        V, M, D2 = enc.shape
        flat = lambda g: g.reshape(M, D2 // 2)  # noqa: E731
        mu, lv, raw = split_raw(enc)
        e = torch.exp(-lv)
        me = e * m.to(e.dtype)
        g_wmu = flat(g_wmu)
        d_mu = me * g_wmu
        d_lv = -me * (flat(g_prec) + mu * g_wmu)
        if ctx.with_cvib:
            g_A, g_P, g_W, g_C = (flat(g) for g in g_cvib[:4])
            u = mu - r
            te = t * e
            d_mu = d_mu + te * (g_W + 2.0 * u * g_C)
            d_lv = d_lv + t * g_A - te * (g_P + u * (g_W + u * g_C))
        d_raw = torch.where((raw >= LOGVAR_MIN) & (raw <= LOGVAR_MAX), d_lv, 0.0)
        d_enc = torch.cat([d_mu.to(enc.dtype), d_raw.to(enc.dtype)], -1)
        return d_enc.view(V, *ctx.lead, D2), None, None


@dataclass
class CVIBStats:
    """The per-step sums of (*) in the module docstring, each [..., D] (T: [...])."""

    T: Tensor
    A: Tensor
    P: Tensor
    W: Tensor
    C: Tensor
    r: Tensor


def view_evidence_from_raw(enc: Tensor, mask: Tensor) -> tuple[Tensor, Tensor]:
    """Eq. 11's view terms from the raw encoder output: enc [V, ..., 2D], mask [V, ...] (1 = present) ->
    (sum_v m_v / var_v, sum_v m_v mu_v / var_v), each [..., D] float32."""
    return _ViewSums.apply(enc, mask, None)


def view_sums_from_raw(enc: Tensor, mask: Tensor, target_mask: Tensor) -> tuple[Tensor, Tensor, CVIBStats]:
    """:func:`view_evidence_from_raw` plus the CVIB sums over the views of ``target_mask`` [V, ...], in the
    same passes."""
    prec, wmu, A, P, W, C, r = _ViewSums.apply(enc, mask, target_mask)
    return prec, wmu, CVIBStats(target_mask.to(P.dtype).sum(0), A, P, W, C, r)


def cvib_from_stats(s: CVIBStats, q_mu: Tensor, q_logvar: Tensor) -> Tensor:
    """sum_v tm_v KL(N(q_mu, exp(q_logvar)) || r^v) by (*): q_* [..., D] -> [...]."""
    delta = q_mu - s.r
    T = s.T.unsqueeze(-1)
    per_dim = s.A - T * (q_logvar + 1.0) + (torch.exp(q_logvar) + delta * delta) * s.P - 2.0 * delta * s.W + s.C
    return 0.5 * per_dim.sum(-1)

"""Diagonal-Gaussian algebra of the MV-SSM: precision-weighted fusion (Eq. 11) and KL divergences.

Distributions are carried as (mean, log-variance) pairs. Log-variances are clamped to
[``LOGVAR_MIN``, ``LOGVAR_MAX``] where they are produced, and ``EPS`` is added to every precision sum, so
neither ``exp`` nor the division can overflow. Fused means are clamped to +-``MEAN_LIMIT``: a learned
transition that is expansive away from the data can otherwise feed its own output back through the filter
until it overflows (seen with a SLAC model under 4 missing views of 5: inf after a few hundred steps of a
falling walker). Beliefs of trained models stay orders of magnitude inside the limit.
"""
from __future__ import annotations

import torch
from torch import Tensor

LOGVAR_MIN = -10.0
LOGVAR_MAX = 8.0
EPS = 1e-6
MEAN_LIMIT = 1e3


def clamp_logvar(logvar: Tensor) -> Tensor:
    return logvar.clamp(LOGVAR_MIN, LOGVAR_MAX)


def fuse(prior_mu: Tensor, prior_logvar: Tensor, view_mu: Tensor, view_logvar: Tensor,
         mask: Tensor, eps: float = EPS) -> tuple[Tensor, Tensor]:
    """Eq. 11: inverse-variance weighted product of the prior expert and the AVAILABLE view experts.

    prior_*: [..., D]; view_*: [V, ..., D]; mask: [V, ...] in {0, 1} (0 = view missing, i.e. var = inf).
    Returns the joint (mu clamped to +-MEAN_LIMIT, logvar), both [..., D]. With every view masked the result
    is the prior.
    """
    prec_v = torch.exp(-view_logvar) * mask.unsqueeze(-1)
    prec_0 = torch.exp(-prior_logvar)
    prec = prec_0 + prec_v.sum(0) + eps
    mu = (prec_0 * prior_mu + (prec_v * view_mu).sum(0)) / prec
    return mu.clamp(-MEAN_LIMIT, MEAN_LIMIT), -torch.log(prec)


def view_evidence(view_mu: Tensor, view_logvar: Tensor, mask: Tensor) -> tuple[Tensor, Tensor]:
    """The views' share of Eq. 11, summed over v: (sum_v m_v / var_v, sum_v m_v mu_v / var_v).

    The unrolled filter computes this for every step at once, outside the recurrence.
    """
    prec_v = torch.exp(-view_logvar) * mask.unsqueeze(-1)
    return prec_v.sum(0), (prec_v * view_mu).sum(0)


def fuse_with_evidence(prior_mu: Tensor, prior_logvar: Tensor, prec_views: Tensor, weighted_mu_views: Tensor,
                       eps: float = EPS) -> tuple[Tensor, Tensor]:
    """Eq. 11 given the precomputed :func:`view_evidence`; returns (mu, logvar)."""
    prec_0 = torch.exp(-prior_logvar)
    prec = prec_0 + prec_views + eps
    mu = (prec_0 * prior_mu + weighted_mu_views) / prec
    return mu.clamp(-MEAN_LIMIT, MEAN_LIMIT), -torch.log(prec)


def kl_normal(mu_q: Tensor, logvar_q: Tensor, mu_p: Tensor, logvar_p: Tensor) -> Tensor:
    """KL(N(mu_q, var_q) || N(mu_p, var_p)) summed over the last (latent) dimension."""
    return 0.5 * (logvar_p - logvar_q + (torch.exp(logvar_q) + (mu_q - mu_p) ** 2) * torch.exp(-logvar_p)
                  - 1.0).sum(-1)


def kl_standard_normal(mu: Tensor, logvar: Tensor) -> Tensor:
    """KL(N(mu, var) || N(0, I)) summed over the last dimension."""
    return 0.5 * (torch.exp(logvar) + mu**2 - 1.0 - logvar).sum(-1)

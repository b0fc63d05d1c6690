"""One MV-SSM objective with explicit coefficients; F2C, SLAC-style and MVTCAE are settings of it.

Per step t (maximised; the loss is its negative, averaged over steps and the batch):

    J_t = c_nce * I_NCE(t)                                   (Eq. 9; t >= 1)
        + c_recon * sum_v log q^v(o_t^v | s_t)
        - c_kl_prior * KL(p(s_t | o_t, s_{t-1}, a_{t-1}) || r^0(s_t | s_{t-1}, a_{t-1}))
        - c_cvib * sum_v KL(p(s_t | o_t, s_{t-1}, a_{t-1}) || r^v(s_t | o_t^v))

  F2C    (Eq. 10): c_nce = c_recon = V/(V+1), c_kl_prior = c_cvib = 1/(V+1)
  SLAC   (Eq. 7):  c_recon = 1, c_kl_prior = 1, c_nce = c_cvib = 0
  MVTCAE (Eq. 3):  c_recon = (V-1)/V, c_cvib = 1/V, c_nce = c_kl_prior = 0; no transition (prior N(0, I))

The sums over v run over the views present in the DATA (``target_mask``); the fusion uses ``mask``
(data availability AND any training-time view dropout), so dropped views are still reconstructed.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import Tensor, nn

from .gaussian import kl_normal
from .mvssm import MVSSM, FilterOutput


@dataclass(frozen=True)
class Coefficients:
    nce: float
    recon: float
    kl_prior: float
    cvib: float

    @classmethod
    def f2c(cls, V: int) -> Coefficients:
        return cls(nce=V / (V + 1), recon=V / (V + 1), kl_prior=1 / (V + 1), cvib=1 / (V + 1))

    @classmethod
    def slac(cls, V: int = 0) -> Coefficients:
        return cls(nce=0.0, recon=1.0, kl_prior=1.0, cvib=0.0)

    @classmethod
    def mvtcae(cls, V: int) -> Coefficients:
        return cls(nce=0.0, recon=(V - 1) / V, kl_prior=0.0, cvib=1 / V)

    @classmethod
    def for_method(cls, method: str, V: int) -> Coefficients:
        table = {"f2c": cls.f2c, "slac": cls.slac, "mvtcae": cls.mvtcae}
        if method not in table:
            raise ValueError(f"no MV-SSM objective named {method!r}; choose one of {sorted(table)}")
        return table[method](V)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


class MVSSMObjective(nn.Module):
    """Loss module: ``forward(model, batch)`` -> dict of named terms (``loss`` is what to minimise)."""

    def __init__(self, coefficients: Coefficients):
        super().__init__()
        self.c = coefficients

    def terms(self, model: MVSSM, out: FilterOutput, vec: Tensor, images: list[Tensor], prev_action: Tensor,
              target_mask: Tensor) -> dict[str, Tensor]:
        H, B, D = out.samples.shape
        tm = target_mask.to(torch.float32).movedim(-1, 0)                              # [V, H, B]
        ll = model.log_likelihood(out.samples.reshape(H * B, D), vec.reshape(H * B, *vec.shape[2:]),
                                  [im.reshape(H * B, *im.shape[2:]) for im in images]).view(-1, H, B)
        recon_v = ll * tm
        kl_prior = kl_normal(out.post_mu, out.post_logvar, out.prior_mu, out.prior_logvar)  # [H, B]
        zero = out.samples.new_zeros(())
        if self.c.cvib:
            cvib = model.cvib(out, target_mask)
        else:
            cvib = out.samples.new_zeros(H, B)
        if self.c.nce and H > 1:
            nce = model.nce(out.samples[:-1], prev_action[1:], out.samples[1:]).mean()
        else:
            nce = zero
        recon = recon_v.sum(0).mean()
        kl_prior_m, cvib_m = kl_prior.mean(), cvib.mean()
        objective = self.c.nce * nce + self.c.recon * recon - self.c.kl_prior * kl_prior_m - self.c.cvib * cvib_m
        terms = {"loss": -objective, "nce": nce, "recon": recon, "kl_prior": kl_prior_m, "cvib": cvib_m}
        per_view = recon_v.detach().sum((1, 2)) / tm.sum((1, 2)).clamp_min(1.0)
        for v, val in zip(model.views, per_view):
            terms[f"recon/{v.name}"] = val
        return terms

    def forward(self, model: MVSSM, batch: dict[str, Tensor | list[Tensor]], sample: bool = True
                ) -> dict[str, Tensor]:
        out = model.filter(batch["vec"], batch["images"], batch["prev_action"], batch["mask"], sample=sample,
                           target_mask=batch["target_mask"] if self.c.cvib else None)
        return self.terms(model, out, batch["vec"], batch["images"], batch["prev_action"], batch["target_mask"])

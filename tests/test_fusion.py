"""Eq. 11 fusion and the KL terms against closed forms and torch.distributions."""
import math

import pytest
import torch
from torch.distributions import Normal, kl_divergence

from f2c_core.gaussian import EPS, fuse, fuse_with_evidence, kl_normal, kl_standard_normal, view_evidence


def _gauss(*shape, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(*shape, generator=g, dtype=torch.float64), torch.randn(*shape, generator=g, dtype=torch.float64)


@pytest.mark.parametrize("V", [1, 3, 7])
def test_fusion_is_the_closed_form_product_of_gaussians(V):
    p_mu, p_lv = _gauss(4, 6, seed=1)
    v_mu, v_lv = _gauss(V, 4, 6, seed=2)
    mask = torch.ones(V, 4, dtype=torch.float64)
    mu, lv = fuse(p_mu, p_lv, v_mu, v_lv, mask, eps=0.0)
    # product of V+1 Gaussian densities, evaluated on a grid: its normalised form is N(mu, var)
    x = torch.linspace(-6, 6, 20001, dtype=torch.float64).view(-1, 1, 1)
    log_dens = Normal(p_mu, torch.exp(0.5 * p_lv)).log_prob(x)
    for v in range(V):
        log_dens = log_dens + Normal(v_mu[v], torch.exp(0.5 * v_lv[v])).log_prob(x)
    w = torch.softmax(log_dens, dim=0)
    grid_mean = (w * x).sum(0)
    grid_var = (w * (x - grid_mean) ** 2).sum(0)
    torch.testing.assert_close(mu, grid_mean, atol=1e-6, rtol=1e-6)
    torch.testing.assert_close(torch.exp(lv), grid_var, atol=1e-6, rtol=1e-5)
    # and the textbook formula
    prec = torch.exp(-p_lv) + torch.exp(-v_lv).sum(0)
    torch.testing.assert_close(mu, (p_mu * torch.exp(-p_lv) + (v_mu * torch.exp(-v_lv)).sum(0)) / prec)


def test_masked_view_equals_infinite_variance_and_dropping_it():
    p_mu, p_lv = _gauss(5, 3, seed=3)
    v_mu, v_lv = _gauss(4, 5, 3, seed=4)
    mask = torch.ones(4, 5, dtype=torch.float64)
    mask[2] = 0
    mu, lv = fuse(p_mu, p_lv, v_mu, v_lv, mask)
    huge = v_lv.clone()
    huge[2] = 80.0  # var = e^80: numerically infinite
    mu_inf, lv_inf = fuse(p_mu, p_lv, v_mu, huge, torch.ones_like(mask))
    torch.testing.assert_close(mu, mu_inf)
    torch.testing.assert_close(lv, lv_inf)
    keep = [0, 1, 3]
    mu_drop, lv_drop = fuse(p_mu, p_lv, v_mu[keep], v_lv[keep], torch.ones(3, 5, dtype=torch.float64))
    torch.testing.assert_close(mu, mu_drop)
    torch.testing.assert_close(lv, lv_drop)


def test_all_missing_returns_the_prior():
    p_mu, p_lv = _gauss(5, 3, seed=5)
    v_mu, v_lv = _gauss(4, 5, 3, seed=6)
    none = torch.zeros(4, 5, dtype=torch.float64)
    mu, lv = fuse(p_mu, p_lv, v_mu, v_lv, none, eps=0.0)
    torch.testing.assert_close(mu, p_mu)
    torch.testing.assert_close(lv, p_lv)
    # with the default eps the prior is returned up to eps
    mu, lv = fuse(p_mu, p_lv, v_mu, v_lv, none)
    torch.testing.assert_close(lv, -torch.log(torch.exp(-p_lv) + EPS))
    torch.testing.assert_close(mu, p_mu, atol=1e-5, rtol=1e-5)


def test_evidence_form_equals_direct_fusion():
    p_mu, p_lv = _gauss(2, 5, 3, seed=7)
    v_mu, v_lv = _gauss(4, 2, 5, 3, seed=8)
    mask = (torch.rand(4, 2, 5) > 0.5).double()
    a = fuse(p_mu, p_lv, v_mu, v_lv, mask)
    b = fuse_with_evidence(p_mu, p_lv, *view_evidence(v_mu, v_lv, mask))
    torch.testing.assert_close(a, b)


def test_fusion_never_overflows_at_clamp_extremes():
    from f2c_core.gaussian import LOGVAR_MAX, LOGVAR_MIN
    p_mu = torch.zeros(3)
    p_lv = torch.full((3,), LOGVAR_MAX)
    v_mu = torch.tensor([[1e3, -1e3, 0.0]] * 2)
    v_lv = torch.tensor([[LOGVAR_MIN] * 3, [LOGVAR_MAX] * 3])
    mu, lv = fuse(p_mu, p_lv, v_mu, v_lv, torch.ones(2))
    assert torch.isfinite(mu).all() and torch.isfinite(lv).all()


def test_kl_matches_torch_distributions():
    mq, lq = _gauss(6, 4, seed=9)
    mp, lp = _gauss(6, 4, seed=10)
    ref = kl_divergence(Normal(mq, torch.exp(0.5 * lq)), Normal(mp, torch.exp(0.5 * lp))).sum(-1)
    torch.testing.assert_close(kl_normal(mq, lq, mp, lp), ref)
    ref0 = kl_divergence(Normal(mq, torch.exp(0.5 * lq)), Normal(torch.zeros_like(mq), torch.ones_like(mq))).sum(-1)
    torch.testing.assert_close(kl_standard_normal(mq, lq), ref0)
    torch.testing.assert_close(kl_normal(mq, lq, torch.zeros_like(mq), torch.zeros_like(lq)), ref0)
    assert math.isclose(float(kl_normal(mq, lq, mq, lq).abs().max()), 0.0, abs_tol=1e-12)

"""The per-view sums of f2c_core/view_experts.py against the plain formulas (Eq. 11 and the CVIB KL sum),
values and float64 gradients, including clamped log-variances, dropout-style masks and all-missing steps."""
from __future__ import annotations

import torch

from f2c_core.gaussian import LOGVAR_MAX, LOGVAR_MIN, clamp_logvar, kl_normal, view_evidence
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.objectives import Coefficients, MVSSMObjective
from f2c_core.view_experts import cvib_from_stats, view_evidence_from_raw, view_sums_from_raw
from f2c_core.views import ViewSpec


def _inputs(V=5, H=3, B=4, D=6, seed=0, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    enc = torch.randn(V, H, B, 2 * D, generator=g, dtype=dtype) * 2
    enc[..., D] = LOGVAR_MAX + 3.0          # some log-variances beyond the clamp on both sides
    enc[..., D + 1] = LOGVAR_MIN - 2.0
    tm = (torch.rand(V, H, B, generator=g) > 0.3).to(dtype)
    m = tm * (torch.rand(V, H, B, generator=g) > 0.3).to(dtype)     # fusion mask: a subset (view dropout)
    m[:, 0, 0] = 0.0                                                 # a step with no view in the fusion
    tm[:, 0, 1] = 0.0                                                # a step with no view in the data
    q_mu = torch.randn(H, B, D, generator=g, dtype=dtype)
    q_lv = torch.randn(H, B, D, generator=g, dtype=dtype) - 1
    return enc, m, tm, q_mu, q_lv


def _reference(enc, m, tm, q_mu, q_lv):
    D = enc.shape[-1] // 2
    mu, lv = enc[..., :D], clamp_logvar(enc[..., D:])
    prec, wmu = view_evidence(mu, lv, m)
    cvib = (kl_normal(q_mu.unsqueeze(0), q_lv.unsqueeze(0), mu, lv) * tm).sum(0)
    return prec, wmu, cvib


def _ours(enc, m, tm, q_mu, q_lv):
    prec, wmu, stats = view_sums_from_raw(enc, m, tm)
    return prec, wmu, cvib_from_stats(stats, q_mu, q_lv)


def test_values_match_the_plain_formulas():
    args = _inputs()
    for a, b in zip(_ours(*args), _reference(*args)):
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-9)
    prec, wmu = view_evidence_from_raw(args[0], args[1])
    torch.testing.assert_close(prec, _reference(*args)[0])
    torch.testing.assert_close(wmu, _reference(*args)[1])


def test_gradients_match_autograd_through_the_plain_formulas():
    enc, m, tm, q_mu, q_lv = _inputs(seed=1)
    g = torch.Generator().manual_seed(2)
    w_prec, w_wmu = torch.randn(q_mu.shape, generator=g, dtype=enc.dtype), torch.randn(q_mu.shape, generator=g,
                                                                                       dtype=enc.dtype)
    w_cvib = torch.randn(q_mu.shape[:-1], generator=g, dtype=enc.dtype)
    grads = []
    for fn in (_ours, _reference):
        leaves = [x.clone().requires_grad_(True) for x in (enc, q_mu, q_lv)]
        prec, wmu, cvib = fn(leaves[0], m, tm, leaves[1], leaves[2])
        ((prec * w_prec).sum() + (wmu * w_wmu).sum() + (cvib * w_cvib).sum()).backward()
        grads.append([x.grad for x in leaves])
    for ours, ref in zip(*grads):
        torch.testing.assert_close(ours, ref, rtol=1e-9, atol=1e-9)
    assert (grads[0][0][..., 6] == 0).all() and (grads[0][0][..., 7] == 0).all()   # clamped: no gradient
    # the evidence-only function has the same gradient as the plain Eq. 11
    for fn in (view_evidence_from_raw, lambda e, mm: _reference(e, mm, tm, q_mu, q_lv)[:2]):
        e = enc.clone().requires_grad_(True)
        p, w = fn(e, m)
        ((p * w_prec).sum() + (w * w_wmu).sum()).backward()
        grads.append(e.grad)
    torch.testing.assert_close(grads[-2], grads[-1], rtol=1e-9, atol=1e-9)


def test_float32_cvib_is_accurate_on_bf16_encoder_outputs():
    """The rearranged sum (*) in float32 from bfloat16 encoder outputs vs the plain KL in float64."""
    enc, m, tm, q_mu, q_lv = _inputs(V=24, H=8, B=64, D=24, seed=3)
    enc = enc.to(torch.bfloat16)
    ref = _reference(enc.double(), m, tm, q_mu, q_lv)[2]
    ours = _ours(enc, m.float(), tm.float(), q_mu.float(), q_lv.float())[2]
    torch.testing.assert_close(ours.double(), ref, rtol=1e-4, atol=1e-3)


def test_objective_uses_the_sums_and_equals_the_plain_cvib():
    views = [ViewSpec("a", "real", size=3), ViewSpec("b", "binary", size=2), ViewSpec("c", "real", size=4)]
    torch.manual_seed(0)
    model = MVSSM(views, 2, ModelConfig(latent_dim=5, hidden_dim=16))
    H, B = 4, 6
    vec, _ = model.pack_views({"a": torch.randn(H, B, 3), "b": (torch.rand(H, B, 2) > 0.5).float(),
                               "c": torch.randn(H, B, 4)}, (H, B))
    tm = (torch.rand(H, B, 3) > 0.2).float()
    batch = {"vec": vec, "images": [], "prev_action": torch.randn(H, B, 2), "mask": tm * (torch.rand(H, B, 3) > 0.3),
             "target_mask": tm}
    out = model.filter(batch["vec"], [], batch["prev_action"], batch["mask"], sample=False, target_mask=tm)
    assert out.cvib_stats is not None
    plain = (kl_normal(out.post_mu.unsqueeze(0), out.post_logvar.unsqueeze(0), out.view_mu, out.view_logvar)
             * tm.movedim(-1, 0)).sum(0)
    torch.testing.assert_close(model.cvib(out, tm), plain, rtol=1e-5, atol=1e-5)
    terms = MVSSMObjective(Coefficients.f2c(3))(model, batch, sample=False)
    torch.testing.assert_close(terms["cvib"], plain.mean(), rtol=1e-5, atol=1e-5)

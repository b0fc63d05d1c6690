"""The one objective reduces term by term to Eq. 10 (F2C), Eq. 7 (SLAC) and Eq. 3 (MVTCAE)."""
import math

import pytest
import torch
import torch.nn.functional as F
from torch.distributions import Bernoulli, Normal, kl_divergence

from f2c_core.infonce import info_nce
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.objectives import Coefficients, MVSSMObjective

from .conftest import random_batch


def reference_terms(model: MVSSM, batch):
    """Every term computed independently with torch.distributions from one deterministic filter pass."""
    out = model.filter(batch["vec"], batch["images"], batch["prev_action"], batch["mask"], sample=False)
    H, B, D = out.samples.shape
    post = Normal(out.post_mu, torch.exp(0.5 * out.post_logvar))
    prior = Normal(out.prior_mu, torch.exp(0.5 * out.prior_logvar))
    kl_prior = kl_divergence(post, prior).sum(-1).mean()
    cvib = 0.0
    recon = 0.0
    dec, _ = model.decode(out.samples.reshape(H * B, D))
    raw = batch["vec"].reshape(H * B, *batch["vec"].shape[2:])
    norm = model.normalize(raw)
    for v, view in enumerate(model.views):
        r_v = Normal(out.view_mu[v], torch.exp(0.5 * out.view_logvar[v]))
        cvib = cvib + kl_divergence(post, r_v).sum(-1).mean()
        d = view.size
        if view.kind == "binary":
            lp = Bernoulli(logits=dec[v, :, :d]).log_prob(raw[:, v, :d])
        else:
            lp = Normal(dec[v, :, :d], model.cfg.decoder_std).log_prob(norm[:, v, :d])
        recon = recon + lp.sum(-1).mean()
    f = model.critic_f(torch.cat([out.samples[:-1], batch["prev_action"][1:]], -1))
    h = model.critic_h(out.samples[1:])
    logits = h @ f.transpose(1, 2)
    nce = (math.log(B) + torch.log_softmax(logits, -1).diagonal(dim1=1, dim2=2)).mean()
    return {"nce": nce, "recon": recon, "kl_prior": kl_prior, "cvib": cvib, "out": out}


@pytest.fixture
def model(bipedal_views):
    torch.manual_seed(0)
    return MVSSM(bipedal_views, 4, ModelConfig(latent_dim=6, hidden_dim=16, critic_dim=8)).double()


def _batch(model, **kw):
    b = random_batch(model, H=5, B=7, **kw)
    return {k: (v.double() if isinstance(v, torch.Tensor) else v) for k, v in b.items()}


def test_f2c_is_eq10(model):
    V = model.n_views
    batch = _batch(model)
    ref = reference_terms(model, batch)
    terms = MVSSMObjective(Coefficients.f2c(V))(model, batch, sample=False)
    for k in ("nce", "recon", "kl_prior", "cvib"):
        torch.testing.assert_close(terms[k], ref[k])
    expected = -(V / (V + 1) * (ref["nce"] + ref["recon"]) - 1 / (V + 1) * (ref["kl_prior"] + ref["cvib"]))
    torch.testing.assert_close(terms["loss"], expected)


def test_slac_is_eq7(model):
    batch = _batch(model)
    ref = reference_terms(model, batch)
    terms = MVSSMObjective(Coefficients.slac())(model, batch, sample=False)
    torch.testing.assert_close(terms["loss"], -(ref["recon"] - ref["kl_prior"]))
    torch.testing.assert_close(terms["recon"], ref["recon"])
    torch.testing.assert_close(terms["kl_prior"], ref["kl_prior"])
    assert Coefficients.slac() == Coefficients(nce=0.0, recon=1.0, kl_prior=1.0, cvib=0.0)


def test_mvtcae_is_eq3(bipedal_views):
    torch.manual_seed(1)
    m = MVSSM(bipedal_views, 4, ModelConfig(latent_dim=6, hidden_dim=16, transition="none")).double()
    V = m.n_views
    batch = _batch(m)
    ref = reference_terms(m, batch)
    # no transition: the prior expert is N(0, I) at every step
    assert torch.all(ref["out"].prior_mu == 0) and torch.all(ref["out"].prior_logvar == 0)
    terms = MVSSMObjective(Coefficients.mvtcae(V))(m, batch, sample=False)
    torch.testing.assert_close(terms["loss"], -((V - 1) / V * ref["recon"] - 1 / V * ref["cvib"]))
    torch.testing.assert_close(terms["cvib"], ref["cvib"])


def test_masks_restrict_the_fusion_not_the_targets(model):
    batch = _batch(model)
    batch["mask"][:, :, 4] = 0  # lidar hidden from the fusion (view dropout) but present in the data
    terms = MVSSMObjective(Coefficients.f2c(5))(model, batch, sample=False)
    ref = reference_terms(model, batch)
    torch.testing.assert_close(terms["recon"], ref["recon"])  # still reconstructed
    out = ref["out"]
    # and the joint belief did not use it
    from f2c_core.gaussian import fuse
    m5 = torch.ones(5, *out.post_mu.shape[:2], dtype=torch.float64)
    m5[4] = 0
    mu1, _ = fuse(out.prior_mu, out.prior_logvar, out.view_mu, out.view_logvar, m5)
    torch.testing.assert_close(out.post_mu, mu1)


def test_fused_infonce_matches_log_softmax_and_its_gradient():
    g = torch.Generator().manual_seed(3)
    h = torch.randn(3, 9, 5, generator=g, dtype=torch.float64, requires_grad=True)
    f = torch.randn(3, 9, 5, generator=g, dtype=torch.float64, requires_grad=True)
    w = torch.randn(3, 9, generator=g, dtype=torch.float64)
    ours = info_nce(h, f)
    logits = h @ f.transpose(1, 2)
    ce = F.cross_entropy(logits.reshape(27, 9), torch.arange(9).repeat(3), reduction="none")
    ref = math.log(9) - ce.view(3, 9)
    torch.testing.assert_close(ours, ref)
    gh, gf = torch.autograd.grad((ours * w).sum(), (h, f))
    rh, rf = torch.autograd.grad((ref * w).sum(), (h, f))
    torch.testing.assert_close(gh, rh)
    torch.testing.assert_close(gf, rf)
    # the backward reuses the saved softmax buffer: a second backward through the same graph must fail loudly
    again = info_nce(h, f).sum()
    again.backward(retain_graph=True)
    with pytest.raises(RuntimeError):
        again.backward()
    assert (ours <= math.log(9) + 1e-12).all()


@pytest.mark.parametrize("dtype", [torch.float32, torch.bfloat16])
def test_compiled_info_nce_recompute_path_equals_eager(dtype):
    """Under torch.compile the function saves the logits and recomputes the softmax in its backward."""
    g = torch.Generator().manual_seed(1)
    h = torch.randn(3, 16, 8, generator=g).to(dtype).requires_grad_()
    f = torch.randn(3, 16, 8, generator=g).to(dtype).requires_grad_()
    w = torch.randn(3, 16, generator=g)
    eager = info_nce(h, f)
    ge = torch.autograd.grad((eager * w).sum(), (h, f))
    torch._dynamo.reset()
    compiled = torch.compile(lambda a, b: info_nce(a, b), dynamic=False)(h, f)
    gc = torch.autograd.grad((compiled * w).sum(), (h, f))
    tol = {"atol": 1e-5, "rtol": 1e-5} if dtype == torch.float32 else {"atol": 2e-2, "rtol": 2e-2}
    torch.testing.assert_close(compiled, eager, **tol)
    for a, b in zip(gc, ge):
        torch.testing.assert_close(a.float(), b.float(), **tol)
    assert ge[0].abs().sum() > 0


def test_cmc_loss_is_symmetric_pairwise_infonce(bipedal_views):
    from f2c_core.cmc import CMC

    from .conftest import random_batch
    torch.manual_seed(0)
    cmc = CMC(bipedal_views, 4, ModelConfig(latent_dim=6, hidden_dim=16), temperature=0.2).double()
    batch = {k: (v.double() if isinstance(v, torch.Tensor) else v) for k, v in random_batch(cmc, H=3, B=8).items()}
    batch["mask"][:, :4, 2] = 0  # view 2 missing in some samples: its pairs must not count there
    z = cmc.embed(batch["vec"])
    m = batch["mask"].movedim(-1, 0)
    num, den = 0.0, 0.0
    target = torch.arange(8)
    for a in range(5):
        for b in range(a + 1, 5):
            for t in range(3):
                logits = z[a, t] @ z[b, t].T / 0.2
                ce = 0.5 * (F.cross_entropy(logits, target, reduction="none")
                            + F.cross_entropy(logits.T, target, reduction="none"))
                w = m[a, t] * m[b, t]
                num, den = num + (ce * w).sum(), den + w.sum()
    torch.testing.assert_close(cmc(batch)["loss"], num / den)
    cmc(batch)["loss"].backward()
    assert all(p.grad is not None for p in cmc.parameters())

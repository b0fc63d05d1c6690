"""MV-SSM behaviour: alignment, determinism, gradients, view counts, step/filter agreement."""
import numpy as np
import pytest
import torch

from f2c_core.dataset import SequenceDataset, Trajectories
from f2c_core.errors import ConfigError
from f2c_core.gaussian import clamp_logvar
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.objectives import Coefficients, MVSSMObjective
from f2c_core.train import compile_loss, load_config, train
from f2c_core.views import ViewSpec

from .conftest import random_batch


def echo_trajectories(n_episodes: int, T: int, seed: int) -> Trajectories:
    """o_t = a_{t-1} exactly (o_0 = 0), actions i.i.d. uniform: only a_{t-1} predicts o_t."""
    rng = np.random.default_rng(seed)
    acts = rng.uniform(-1, 1, (n_episodes, T, 2)).astype(np.float32)
    echo = np.zeros_like(acts)
    echo[:, 1:] = acts[:, :-1]
    starts = np.zeros((n_episodes, T), bool)
    starts[:, 0] = True
    dones = np.zeros((n_episodes, T), bool)
    dones[:, -1] = True
    n = n_episodes * T
    return Trajectories([ViewSpec("echo", "real", size=2)], {"echo": echo.reshape(n, 2)}, acts.reshape(n, 2),
                        np.zeros(n, np.float32), starts.reshape(n), dones.reshape(n))


def prior_prediction_error(model: MVSSM, traj: Trajectories, action_lag: int) -> float:
    """Observe o_{t-1}, hide o_t: the belief at t is the prior r^0(s_{t-1}, a_{t-1}); decode it vs o_t."""
    ds = SequenceDataset(traj, 2, action_lag=action_lag)
    batch = ds.batch(ds.starts_arr)
    mask = batch["mask"].clone()
    mask[1] = 0
    with torch.no_grad():
        out = model.filter(batch["vec"], [], batch["prev_action"], mask, sample=False)
        dec, _ = model.decode(out.post_mu[1])
        target = model.normalize(batch["vec"][1]).transpose(0, 1)
    return float(((dec - target) ** 2)[0, :, :2].mean())


def test_alignment_prior_predicts_from_a_t_minus_1_and_a_t_minus_2_fails():
    train_traj, test_traj = echo_trajectories(60, 20, 0), echo_trajectories(20, 20, 1)
    errors = {}
    for lag in (1, 2):
        torch.manual_seed(0)
        model = MVSSM(train_traj.views, 2, ModelConfig(latent_dim=4, hidden_dim=32, critic_dim=16))
        ds = SequenceDataset(train_traj, 4, action_lag=lag)
        mean = train_traj.obs["echo"].mean(0)
        std = train_traj.obs["echo"].std(0)
        model.set_normalization(mean[None], std[None])
        obj = MVSSMObjective(Coefficients.f2c(1))
        opt = torch.optim.Adam(model.parameters(), 3e-3)
        rng = np.random.default_rng(0)
        for _ in range(6):
            for batch in ds.iterate(64, rng, drop_last=True):
                loss = obj(model, batch)["loss"]
                opt.zero_grad()
                loss.backward()
                opt.step()
        errors[lag] = prior_prediction_error(model, test_traj, lag)
    print(f"prior prediction MSE (standardised units): a_(t-1): {errors[1]:.3f}, a_(t-2): {errors[2]:.3f}")
    assert errors[1] < 0.25, errors
    assert errors[2] > 0.7, errors          # o_t is independent of a_(t-2): about the variance, 1
    assert errors[1] < 0.3 * errors[2], errors


def _train_losses(views, seed):
    torch.manual_seed(seed)
    model = MVSSM(views, 3, ModelConfig(latent_dim=5, hidden_dim=16, critic_dim=8))
    obj = MVSSMObjective(Coefficients.f2c(len(views)))
    opt = torch.optim.Adam(model.parameters(), 1e-3, fused=True)
    losses = []
    for i in range(5):
        torch.manual_seed(seed * 100 + i)
        batch = random_batch(model, seed=i)
        loss = obj(model, batch)["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return losses


def test_same_seed_same_losses(bipedal_views):
    assert _train_losses(bipedal_views, 3) == _train_losses(bipedal_views, 3)
    assert _train_losses(bipedal_views, 3) != _train_losses(bipedal_views, 4)


@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm"])
def test_gradients_reach_every_module(bipedal_views, transition):
    views = bipedal_views + [ViewSpec("cam", "image", shape=(3, 16, 16))]
    torch.manual_seed(0)
    model = MVSSM(views, 4, ModelConfig(latent_dim=6, hidden_dim=16, critic_dim=8, transition=transition,
                                        image_channels=4))
    batch = random_batch(model)
    MVSSMObjective(Coefficients.f2c(model.n_views))(model, batch)["loss"].backward()
    for name, p in model.named_parameters():
        assert p.grad is not None, f"{name} got no gradient"
        assert p.grad.abs().sum() > 0, f"{name} got a zero gradient"


def test_padded_weight_rows_get_no_gradient_and_do_not_matter(bipedal_views):
    torch.manual_seed(0)
    model = MVSSM(bipedal_views, 4, ModelConfig(latent_dim=6, hidden_dim=16))
    batch = random_batch(model)
    MVSSMObjective(Coefficients.f2c(5))(model, batch)["loss"].backward()
    w0 = model.view_encoder.weights[0]
    for i, v in enumerate(model.vector_views):
        assert torch.all(w0.grad[i, v.size:] == 0)
        assert torch.all(w0[i, v.size:] == 0)


@pytest.mark.parametrize("V", [1, 2, 5, 13, 64])
def test_any_number_of_views_of_different_sizes(V):
    sizes = [1 + (3 * i) % 7 for i in range(V)]
    views = [ViewSpec(f"v{i}", "binary" if i % 4 == 3 else "real", size=s) for i, s in enumerate(sizes)]
    torch.manual_seed(V)
    model = MVSSM(views, 2, ModelConfig(latent_dim=4, hidden_dim=8, critic_dim=4))
    batch = random_batch(model, H=3, B=5, p_missing=0.3)
    terms = MVSSMObjective(Coefficients.f2c(V))(model, batch)
    assert torch.isfinite(terms["loss"])
    terms["loss"].backward()
    b = model.step(None, torch.zeros(5, 2), batch["vec"][0], mask=batch["mask"][0])
    assert b.mean.shape == (5, 4) and torch.isfinite(b.logvar).all()


@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm", "none"])
def test_step_by_step_equals_unrolled_filter(bipedal_views, transition):
    """The tick used at acting time and the training filter are the same computation."""
    views = [bipedal_views[3], bipedal_views[0], ViewSpec("cam", "image", shape=(1, 8, 8)), bipedal_views[4]]
    torch.manual_seed(0)
    model = MVSSM(views, 4, ModelConfig(latent_dim=6, hidden_dim=16, transition=transition, image_channels=4))
    model.set_normalization(torch.rand(3, 10) - 0.5, torch.rand(3, 10) + 0.5)
    batch = random_batch(model, H=6, B=3, p_missing=0.4)
    with torch.no_grad():
        out = model.filter(batch["vec"], batch["images"], batch["prev_action"], batch["mask"], sample=False)
        belief = None
        for t in range(6):
            belief = model.step(belief, batch["prev_action"][t], batch["vec"][t], [batch["images"][0][t]],
                                batch["mask"][t])
            torch.testing.assert_close(belief.mean, out.post_mu[t])
            torch.testing.assert_close(belief.logvar, out.post_logvar[t])


def test_lstm_prior_is_one_lstm_layer_and_one_fc_layer_carrying_h_and_c(bipedal_views):
    """transition='lstm' (paper appendix D, SUMO: 1 LSTM layer & 1 fully connected layer): an nn.LSTMCell over
    [s_{t-1}, a_{t-1}], then one Linear to (mu_0, logvar_0); the recurrent state is carried as [h | c]."""
    torch.manual_seed(0)
    model = MVSSM(bipedal_views, 4, ModelConfig(latent_dim=6, hidden_dim=16, transition="lstm", lstm_dim=7))
    assert isinstance(model.transition_rnn, torch.nn.LSTMCell) and model.transition_rnn.hidden_size == 7
    assert [type(m) for m in model.transition_prior] == [torch.nn.Linear]
    assert model.transition_prior[0].in_features == 7 and model.transition_prior[0].out_features == 12
    g = torch.Generator().manual_seed(1)
    s, a = torch.randn(3, 6, generator=g), torch.randn(3, 4, generator=g)
    with torch.no_grad():
        mu, lv, state = model.transition(s, a)                 # None: zero (h, c)
        assert state.shape == (3, 14)
        h, c = model.transition_rnn(torch.cat([s, a], -1))
        torch.testing.assert_close(state, torch.cat([h, c], -1))
        ref_mu, ref_lv = model.transition_prior(h).split(6, -1)
        torch.testing.assert_close(mu, ref_mu)
        torch.testing.assert_close(lv, clamp_logvar(ref_lv))
        mu2, _, state2 = model.transition(mu, a, state)       # the state is carried, c included
        h2, c2 = model.transition_rnn(torch.cat([mu, a], -1), (h, c))
        torch.testing.assert_close(state2, torch.cat([h2, c2], -1))
        torch.testing.assert_close(mu2, model.transition_prior(h2)[:, :6])
        b = model.step(None, a, torch.randn(3, 5, 10, generator=g))
        assert b.hidden is None                                # the N(0, I) first step runs no cell
        b = model.step(b, a, torch.randn(3, 5, 10, generator=g))
        assert b.hidden.shape == (3, 14)


@pytest.mark.parametrize("transition", ["gru", "lstm"])
def test_recurrent_prior_checkpoint_round_trip(tmp_path, bipedal_views, transition):
    """save_checkpoint / load_model keep the recurrent prior: same config, weights and beliefs (torch and the numpy
    filter of the loaded model) over a sequence with missing views; a GRU checkpoint written before lstm_dim existed
    (no such key) still loads."""
    from f2c_core.checkpoint import load_model, save_checkpoint
    from f2c_core.fast_step import NumpyBeliefFilter

    torch.manual_seed(0)
    model = MVSSM(bipedal_views, 4, ModelConfig(latent_dim=6, hidden_dim=16, transition=transition, gru_dim=9,
                                                lstm_dim=7)).eval()
    model.set_normalization(torch.rand(5, 10) - 0.5, torch.rand(5, 10) + 0.5)
    save_checkpoint(tmp_path / "m.pt", model, "f2c", {})
    loaded, ckpt = load_model(tmp_path / "m.pt", bipedal_views)
    assert loaded.cfg == model.cfg and ckpt["model_config"]["transition"] == transition
    assert type(loaded.transition_rnn) is type(model.transition_rnn)
    sd = model.state_dict()
    assert sd.keys() == loaded.state_dict().keys() and all(torch.equal(sd[k], loaded.state_dict()[k]) for k in sd)
    batch = random_batch(model, H=8, B=2, p_missing=0.5)
    filt = NumpyBeliefFilter.from_model(loaded)
    with torch.no_grad():
        a = model.filter(batch["vec"], [], batch["prev_action"], batch["mask"], sample=False)
        b = loaded.filter(batch["vec"], [], batch["prev_action"], batch["mask"], sample=False)
        torch.testing.assert_close(a.post_mu, b.post_mu, rtol=0, atol=0)
        for t in range(8):
            mean, _ = filt.step(batch["prev_action"][t, 0].numpy(), batch["vec"][t, 0].numpy(),
                                batch["mask"][t, 0].numpy())
            np.testing.assert_allclose(mean, a.post_mu[t, 0].numpy(), rtol=0, atol=1e-5)
    if transition == "gru":                               # as written before transition='lstm' existed
        raw = torch.load(tmp_path / "m.pt", weights_only=True)
        del raw["model_config"]["lstm_dim"]
        torch.save(raw, tmp_path / "old.pt")
        old, _ = load_model(tmp_path / "old.pt")
        assert old.cfg.lstm_dim == ModelConfig().lstm_dim and old.cfg.gru_dim == 9
        assert all(torch.equal(sd[k], old.state_dict()[k]) for k in sd)


def test_all_views_missing_gives_the_prior_prediction(bipedal_views):
    torch.manual_seed(0)
    model = MVSSM(bipedal_views, 4, ModelConfig(latent_dim=6, hidden_dim=16))
    batch = random_batch(model, H=2, B=3)
    with torch.no_grad():
        b0 = model.step(None, batch["prev_action"][0], batch["vec"][0])
        b1 = model.step(b0, batch["prev_action"][1], batch["vec"][1], mask=torch.zeros(3, 5))
        mu0, lv0, _ = model.transition(b0.mean, batch["prev_action"][1])
    torch.testing.assert_close(b1.mean, mu0, atol=1e-4, rtol=1e-4)
    torch.testing.assert_close(b1.logvar, lv0, atol=1e-4, rtol=1e-4)


@pytest.mark.parametrize("transition", ["mlp", "lstm"])
def test_tiny_training_run_lowers_validation_loss(tmp_path, transition):
    from f2c_core.synthetic import make_synthetic

    traj = make_synthetic(30, (40, 60), seed=0)
    cfg = load_config(presets=["f2c"], overrides=["epochs=6", "batch_size=64", "eval_every=10", "lr=2e-3",
                                                    f"model.transition={transition}"])
    res = train(cfg, traj, tmp_path, progress=False, tensorboard=True)
    vals = [v["loss"] for v in res["history"]["val"]]
    assert res["best_val_loss"] < vals[0] - 0.5, vals
    assert (tmp_path / "best.pt").exists() and (tmp_path / "metrics.json").exists()
    assert any(p.name.startswith("events.out.tfevents") for p in (tmp_path / "tb").iterdir())


def test_bf16_precision_stays_close_to_fp32_and_compiled_loss_matches(bipedal_views):
    torch.manual_seed(0)
    model = MVSSM(bipedal_views, 4, ModelConfig(latent_dim=6, hidden_dim=16, critic_dim=8))
    batch = random_batch(model, H=4, B=16)
    obj = MVSSMObjective(Coefficients.f2c(5))
    ref = obj(model, batch, sample=False)
    model.set_precision("bf16")
    low = obj(model, batch, sample=False)
    for k in ("loss", "recon", "kl_prior", "cvib", "nce"):
        assert abs(low[k].item() - ref[k].item()) < 0.02 * abs(ref[k].item()) + 0.02, k
    model.set_precision("fp32")
    compiled = torch.compile(lambda b: obj(model, b, sample=False)["loss"])
    torch.testing.assert_close(compiled(batch), ref["loss"], atol=1e-4, rtol=1e-4)
    # the trainer's compile: with sampling, the same seed draws the same noise as eager
    sampled = compile_loss(lambda b: obj(model, b)["loss"])
    torch.manual_seed(3)
    eager = obj(model, batch)["loss"]
    torch.manual_seed(3)
    torch.testing.assert_close(sampled(batch), eager, atol=1e-4, rtol=1e-4)
    torch.manual_seed(4)
    assert abs(sampled(batch).item() - eager.item()) > 1e-6     # and another seed draws other noise
    with pytest.raises(ValueError, match="precision"):
        model.set_precision("fp8")


def test_training_run_is_deterministic_per_seed(tmp_path):
    from f2c_core.synthetic import make_synthetic

    traj = make_synthetic(10, (20, 30), seed=0)
    runs = []
    for i, seed in enumerate((5, 5, 6)):
        cfg = load_config(presets=["smoke"], overrides=[f"seed={seed}", "view_dropout=0.3"])
        runs.append(train(cfg, traj, tmp_path / str(i), progress=False, tensorboard=False)["history"])
    assert runs[0]["train_loss"] == runs[1]["train_loss"]
    assert runs[0]["val"] == runs[1]["val"]
    assert runs[0]["train_loss"] != runs[2]["train_loss"]


def test_interrupted_training_resumes_to_the_same_parameters(tmp_path, monkeypatch):
    """A run killed after a validation continues from resume.pt (mid-epoch, view dropout's and the sampling
    noise's generators included) and ends where an uninterrupted run ends."""
    import f2c_core.train as train_mod
    from f2c_core.synthetic import make_synthetic

    traj = make_synthetic(10, (20, 30), seed=0)
    cfg = load_config(presets=["smoke"], overrides=["view_dropout=0.3", "eval_every=5", "max_steps=40",
                                                      "epochs=100"])
    whole = train(cfg, traj, tmp_path / "whole", progress=False, tensorboard=False)
    steps_per_epoch = whole["train_windows"] // 32
    assert 0 < steps_per_epoch < 40 and steps_per_epoch % 5 != 0      # the kill falls inside an epoch, not at its end

    real, calls = train_mod.evaluate_loss, []

    def dies_at_the_fifth_validation(*a, **k):
        calls.append(1)
        if len(calls) == 5:
            raise KeyboardInterrupt                  # like a SIGKILL after resume.pt of step 20 was written
        return real(*a, **k)

    monkeypatch.setattr(train_mod, "evaluate_loss", dies_at_the_fifth_validation)
    with pytest.raises(KeyboardInterrupt):
        train(cfg, traj, tmp_path / "cut", progress=False, tensorboard=False)
    assert (tmp_path / "cut" / "resume.pt").exists() and not (tmp_path / "cut" / "metrics.json").exists()
    monkeypatch.setattr(train_mod, "evaluate_loss", real)
    again = train(cfg, traj, tmp_path / "cut", progress=False, tensorboard=False)
    assert again["resumed"] and not whole["resumed"] and again["steps"] == whole["steps"] == 40
    assert again["history"]["train_loss"][:20] == whole["history"]["train_loss"][:20]
    assert again["history"]["train_loss"] == whole["history"]["train_loss"]
    assert again["history"]["val"] == whole["history"]["val"]
    a = torch.load(tmp_path / "cut" / "last.pt", weights_only=True)["state_dict"]
    b = torch.load(tmp_path / "whole" / "last.pt", weights_only=True)["state_dict"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert not (tmp_path / "cut" / "resume.pt").exists()     # removed once finished
    calls.clear()
    monkeypatch.setattr(train_mod, "evaluate_loss", dies_at_the_fifth_validation)
    with pytest.raises(KeyboardInterrupt):
        train(cfg, traj, tmp_path / "cut2", progress=False, tensorboard=False)
    monkeypatch.setattr(train_mod, "evaluate_loss", real)
    other = load_config(presets=["smoke"], overrides=["view_dropout=0.3", "eval_every=5", "max_steps=40",
                                                        "epochs=100", "lr=1e-2"])
    with pytest.raises(ConfigError, match="another config"):
        train(other, traj, tmp_path / "cut2", progress=False, tensorboard=False)


def test_patience_stops_when_validation_stops_improving(tmp_path):
    """lr = 0: the first validation is the best there will be, so training stops `patience` validations later."""
    from f2c_core.synthetic import make_synthetic

    traj = make_synthetic(10, (20, 30), seed=0)
    cfg = load_config(presets=["smoke"], overrides=["lr=0", "patience=2", "eval_every=5", "max_steps=0",
                                                      "epochs=100"])
    res = train(cfg, traj, tmp_path, progress=False, tensorboard=False)
    assert res["stopped_early"] and [v["step"] for v in res["history"]["val"]] == [5, 10, 15]
    assert res["steps"] == 15
    cfg = load_config(presets=["smoke"], overrides=["patience=0", "max_steps=20", "eval_every=5", "epochs=100"])
    res = train(cfg, traj, tmp_path / "no_patience", progress=False, tensorboard=False)
    assert not res["stopped_early"] and res["steps"] == 20

"""NumpyBeliefFilter (f2c_core/fast_step.py) against the torch reference MVSSM.step (Eq. 11)."""
from __future__ import annotations

import zlib

import numpy as np
import pytest
import torch

from f2c_core.fast_step import NumpyBeliefFilter
from f2c_core.mvssm import MVSSM, Belief, ModelConfig
from f2c_core.views import ViewSpec

ATOL = 1e-5
STEPS = 30
RESET_AT = 15
ALL_MISSING = (4, RESET_AT + 2, 25)
ACTION_DIM = 4


def _view_sets() -> dict[str, list[ViewSpec]]:
    bipedal = [ViewSpec("angles", "real", size=5), ViewSpec("angular_speeds", "real", size=5),
               ViewSpec("hull_velocity", "real", size=2), ViewSpec("contacts", "binary", size=2),
               ViewSpec("lidar", "real", size=10)]
    g = np.random.default_rng(7)
    many = [ViewSpec(f"v{i}", "binary" if i % 7 == 3 else "real", size=int(g.integers(1, 11)))
            for i in range(50)]
    return {"bipedal": bipedal, "single": [ViewSpec("only", "real", size=3)], "fifty": many}


VIEW_SETS = _view_sets()


def _model(views: list[ViewSpec], transition: str, seed: int) -> MVSSM:
    """A model with random (default-init) weights, plus nonzero weights on the padded input rows of the
    first encoder layer and log-variance biases pushed beyond [LOGVAR_MIN, LOGVAR_MAX], so that the padded
    normalisation and the clamps are exercised too."""
    torch.manual_seed(seed)
    model = MVSSM(views, ACTION_DIM, ModelConfig(transition=transition)).eval()
    D = model.cfg.latent_dim
    with torch.no_grad():
        w0 = model.view_encoder.weights[0]
        for i, d in enumerate(model.vec_sizes):
            w0[i, d:] = 0.1 * torch.randn_like(w0[i, d:])
        lv_bias = model.view_encoder.biases[-1][..., D:]
        lv_bias.add_(6.0 * torch.randn_like(lv_bias))
        if transition != "none":
            model.transition_prior[-1].bias[D:].add_(6.0 * torch.randn(D))
        V, d_max = len(model.vector_views), model.d_max
        mean = torch.randn(V, d_max)
        std = 0.5 + torch.rand(V, d_max)
        for i, v in enumerate(model.vector_views):
            if v.kind == "binary":
                mean[i], std[i] = 0.0, 1.0
        model.set_normalization(mean, std)
    return model


def _episode(model: MVSSM, seed: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Raw padded views [T, 1, V, d_max], actions [T, 1, A], masks [T, 1, V] (some steps all-missing)."""
    g = torch.Generator().manual_seed(seed)
    V, d_max = len(model.vector_views), model.d_max
    vec = torch.zeros(STEPS, 1, V, d_max)
    for i, v in enumerate(model.vector_views):
        x = 2.0 * torch.randn(STEPS, 1, v.size, generator=g)
        vec[..., i, : v.size] = (x > 0).float() if v.kind == "binary" else x
    actions = torch.randn(STEPS, 1, ACTION_DIM, generator=g)
    masks = (torch.rand(STEPS, 1, V, generator=g) > 0.4).float()
    masks[0] = 1.0
    for t in ALL_MISSING:
        masks[t] = 0.0
    return vec, actions, masks


@pytest.mark.parametrize("views", list(VIEW_SETS), ids=list(VIEW_SETS))
@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm", "none"])
def test_matches_torch_step(views: str, transition: str) -> None:
    model = _model(VIEW_SETS[views], transition, seed=zlib.crc32(f"{views}/{transition}".encode()) % 1000)
    filt = NumpyBeliefFilter.from_model(model)
    vec, actions, masks = _episode(model, seed=3)
    belief: Belief | None = None
    filt.reset()
    with torch.inference_mode():
        for t in range(STEPS):
            if t == RESET_AT:
                belief = None
                filt.reset()
            mask_np = masks[t, 0].numpy().astype(bool) if t % 2 else masks[t, 0].numpy()
            mean, logvar = filt.step(actions[t, 0].numpy(), vec[t, 0].numpy(), mask_np)
            belief = model.step(belief, actions[t], vec[t], mask=masks[t])
            np.testing.assert_allclose(mean, belief.mean[0].numpy(), rtol=0, atol=ATOL, err_msg=f"mean, t={t}")
            np.testing.assert_allclose(logvar, belief.logvar[0].numpy(), rtol=0, atol=ATOL,
                                       err_msg=f"logvar, t={t}")
            np.testing.assert_array_equal(filt.mean, mean)
            if transition in ("gru", "lstm") and belief.hidden is not None:   # GRU h, LSTM [h | c]
                np.testing.assert_allclose(filt.hidden, belief.hidden[0].numpy(), rtol=0, atol=ATOL)
            elif transition in ("gru", "lstm"):                            # the N(0, I) step ran no cell
                np.testing.assert_array_equal(filt.hidden, 0.0)


def test_all_missing_first_step_is_prior() -> None:
    """No view at an episode start: the belief is N(0, I) up to EPS (Eq. 11 with the prior alone)."""
    model = _model(VIEW_SETS["bipedal"], "mlp", seed=1)
    filt = NumpyBeliefFilter.from_model(model)
    mean, logvar = filt.step(np.zeros(ACTION_DIM, np.float32), np.zeros((5, model.d_max), np.float32),
                             np.zeros(5, bool))
    np.testing.assert_allclose(mean, 0.0, atol=ATOL)
    np.testing.assert_allclose(logvar, 0.0, atol=ATOL)


@pytest.mark.parametrize("transition", ["gru", "lstm"])
def test_mask_none_means_all_present_and_outputs_are_read_only_views(transition: str) -> None:
    model = _model(VIEW_SETS["bipedal"], transition, seed=2)
    a, b = NumpyBeliefFilter.from_model(model), NumpyBeliefFilter.from_model(model)
    vec, actions, _ = _episode(model, seed=5)
    for t in range(3):
        ma, la = a.step(actions[t, 0].numpy(), vec[t, 0].numpy())
        mb, lb = b.step(actions[t, 0].numpy(), vec[t, 0].numpy(), np.ones(5, bool))
        np.testing.assert_array_equal(ma, mb)
        np.testing.assert_array_equal(la, lb)
    assert not ma.flags.writeable and not la.flags.writeable
    kept = ma.copy()
    a.step(actions[3, 0].numpy(), vec[3, 0].numpy())
    assert np.shares_memory(ma, a.mean) and not np.array_equal(ma, kept)


def test_pack_masks_absent_views_and_matches_pack_views() -> None:
    model = _model(VIEW_SETS["bipedal"], "mlp", seed=4)
    filt = NumpyBeliefFilter.from_model(model)
    obs = {"angles": np.arange(5.0), "hull_velocity": [1.5, -2.0], "contacts": np.array([1, 0]),
           "lidar": None, "unknown": [1.0]}
    vec, mask = filt.pack(obs)
    np.testing.assert_array_equal(mask, [True, False, True, True, False])
    assert mask.dtype == bool
    ref, _ = model.pack_views(obs)
    np.testing.assert_array_equal(vec, ref.numpy())
    # a second call refills the same buffers: a view present before and absent now is zeroed
    vec2, mask2 = filt.pack({"lidar": np.ones(10)})
    assert vec2 is vec and mask2 is mask
    np.testing.assert_array_equal(mask, [False, False, False, False, True])
    np.testing.assert_array_equal(vec[:4], 0.0)
    np.testing.assert_array_equal(vec[4], 1.0)
    with pytest.raises(ValueError, match="angles"):
        filt.pack({"angles": np.zeros(4)})


def test_pack_then_step_matches_torch() -> None:
    model = _model(VIEW_SETS["bipedal"], "mlp", seed=6)
    filt = NumpyBeliefFilter.from_model(model)
    obs = {"angles": np.linspace(-1, 1, 5), "lidar": np.linspace(0, 1, 10), "contacts": [0, 1]}
    vec, mask = filt.pack(obs)
    mean, logvar = filt.step(np.zeros(ACTION_DIM, np.float32), vec, mask)
    tvec, _ = model.pack_views(obs, (1,))
    with torch.inference_mode():
        ref = model.step(None, torch.zeros(1, ACTION_DIM), tvec, mask=torch.as_tensor(mask[None]).float())
    np.testing.assert_allclose(mean, ref.mean[0].numpy(), rtol=0, atol=ATOL)
    np.testing.assert_allclose(logvar, ref.logvar[0].numpy(), rtol=0, atol=ATOL)


def test_image_views_not_supported() -> None:
    views = [ViewSpec("angles", "real", size=5), ViewSpec("cam0", "image", shape=(3, 16, 16))]
    model = MVSSM(views, ACTION_DIM, ModelConfig(image_channels=4))
    with pytest.raises(NotImplementedError, match="cam0"):
        NumpyBeliefFilter.from_model(model)


@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm"])
def test_non_default_depths(transition: str) -> None:
    """One encoder hidden layer, one prior hidden layer, other widths: the layer programs follow the model."""
    torch.manual_seed(11)
    cfg = ModelConfig(latent_dim=6, hidden_dim=16, encoder_layers=1, transition=transition, transition_layers=1,
                      gru_dim=8, lstm_dim=5)
    model = MVSSM(VIEW_SETS["bipedal"], ACTION_DIM, cfg).eval()
    filt = NumpyBeliefFilter.from_model(model)
    vec, actions, masks = _episode(model, seed=9)
    belief = None
    with torch.inference_mode():
        for t in range(10):
            mean, logvar = filt.step(actions[t, 0].numpy(), vec[t, 0].numpy(), masks[t, 0].numpy())
            belief = model.step(belief, actions[t], vec[t], mask=masks[t])
            np.testing.assert_allclose(mean, belief.mean[0].numpy(), rtol=0, atol=ATOL)
            np.testing.assert_allclose(logvar, belief.logvar[0].numpy(), rtol=0, atol=ATOL)


def test_lstm_cell_matches_torch_over_a_long_episode_with_a_growing_cell_state() -> None:
    """The LSTM prior (paper appendix D, SUMO: 1 LSTM layer & 1 fully connected layer) with its input and forget
    gates saturated open and its tanh gate saturated at +-1: the cell state c grows by ~1 per tick, far beyond the
    tanh range of h, over 200 ticks with every view missing from step 1 (the prior alone); numpy still follows
    torch's LSTMCell (state [h | c] included), with no overflow warning from the saturated sigmoids."""
    model = _model(VIEW_SETS["bipedal"], "lstm", seed=21)
    H = model.cfg.lstm_dim
    with torch.no_grad():
        b_ih = model.transition_rnn.bias_ih
        b_ih[:2 * H].fill_(100.0)                                        # i, f ~ 1
        b_ih[2 * H:3 * H] = 40.0 * torch.randn(H).sign()                 # g ~ +-1
        b_ih[3 * H:] -= 100.0 * (torch.arange(H) % 2)                    # o ~ 0 for every other unit
    filt = NumpyBeliefFilter.from_model(model)
    vec, actions, _ = _episode(model, seed=8)
    none = torch.zeros(1, len(model.views))
    belief: Belief | None = None
    c_max = 0.0
    with torch.inference_mode(), np.errstate(over="raise", invalid="raise"):
        for t in range(200):
            mean, logvar = filt.step(actions[t % STEPS, 0].numpy(), vec[t % STEPS, 0].numpy(),
                                     none[0].numpy() + (t == 0))
            belief = model.step(belief, actions[t % STEPS], vec[t % STEPS], mask=none if t else None)
            np.testing.assert_allclose(mean, belief.mean[0].numpy(), rtol=1e-5, atol=ATOL, err_msg=f"t={t}")
            np.testing.assert_allclose(logvar, belief.logvar[0].numpy(), rtol=1e-5, atol=ATOL)
            if belief.hidden is not None:
                ref = belief.hidden[0].numpy()
                np.testing.assert_allclose(filt.hidden, ref, rtol=1e-5, atol=ATOL)
                c_max = max(c_max, float(np.abs(ref[H:]).max()))
    assert c_max > 100.0                                               # c really left the tanh range


def test_recurrent_weights_are_required_and_checked() -> None:
    from f2c_core.batch_filter import BatchBeliefFilter
    from f2c_core.fast_step import model_arrays

    arrays = model_arrays(_model(VIEW_SETS["single"], "lstm", seed=3))
    assert arrays["gru"] is None and [a.shape[0] for a in arrays["lstm"]] == [4 * 64] * 4
    with pytest.raises(ValueError, match="LSTM cell weights"):
        NumpyBeliefFilter(**{**arrays, "lstm": None})
    with pytest.raises(ValueError, match="LSTM cell weights"):
        BatchBeliefFilter(2, **{**arrays, "lstm": None})
    with pytest.raises(ValueError, match="LSTM weights"):
        NumpyBeliefFilter(**{**arrays, "lstm": tuple(a[:-4] for a in arrays["lstm"])})
    with pytest.raises(ValueError, match="'lstm'"):
        NumpyBeliefFilter(**{**arrays, "transition": "rnn"})


def test_an_expansive_transition_saturates_instead_of_overflowing() -> None:
    """A prior that blows up its own input (weights x 30) with every view missing: the fused mean saturates at
    +-MEAN_LIMIT in torch and numpy alike, never inf/NaN (it overflowed float32 after ~100 steps before)."""
    from f2c_core.gaussian import MEAN_LIMIT

    model = _model(VIEW_SETS["bipedal"], "mlp", seed=5)     # (a GRU prior is bounded by its tanh)
    with torch.no_grad():
        for p in model.transition_prior.parameters():
            p.mul_(30.0)
    filt = NumpyBeliefFilter.from_model(model)
    vec, actions, _ = _episode(model, seed=4)
    none = torch.zeros(1, len(model.views))
    belief: Belief | None = None
    filt.reset()
    with torch.inference_mode(), np.errstate(over="raise", invalid="raise"):
        for t in range(300):
            mean, _ = filt.step(actions[t % STEPS, 0].numpy(), vec[t % STEPS, 0].numpy(), none[0].numpy())
            belief = model.step(belief, actions[t % STEPS], vec[t % STEPS], mask=none if t else None)
    assert np.isfinite(mean).all() and np.abs(mean).max() == pytest.approx(MEAN_LIMIT)
    assert torch.isfinite(belief.mean).all() and belief.mean.abs().max().item() == pytest.approx(MEAN_LIMIT)


@pytest.mark.parametrize("views", ["bipedal", "fifty"])
@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm", "none"])
def test_encode_view_then_step_encoded_equals_step(views: str, transition: str) -> None:
    """The tick spread over message arrivals (encode_view per view, prepare_prior once the action is known,
    step_encoded at the tick) gives exactly what one step gives: views arriving in a shuffled order, some
    arriving twice (the latest counts), missing ones stale from an earlier tick, a prior prepared for a
    different action than the one used (recomputed), resets."""
    model = _model(VIEW_SETS[views], transition, seed=11)
    one, spread = NumpyBeliefFilter.from_model(model), NumpyBeliefFilter.from_model(model)
    vec, actions, masks = _episode(model, seed=5)
    g = np.random.default_rng(0)
    sizes = [v.size for v in model.vector_views]
    for t in range(STEPS):
        if t == RESET_AT:
            one.reset()
            spread.reset()
        x, a, m = vec[t, 0].numpy(), actions[t, 0].numpy(), masks[t, 0].numpy()
        present = [i for i in range(len(sizes)) if m[i]]
        for i in g.permutation(present):
            if g.random() < 0.2:       # an earlier message of the same view, overwritten by the latest
                spread.encode_view(i, g.normal(size=sizes[i]).astype(np.float32))
            spread.encode_view(i, x[i, :sizes[i]])
        expected = [b.copy() for b in one.step(a, x, m)]
        got = spread.step_encoded(a, m)
        np.testing.assert_array_equal(got[0], expected[0], err_msg=f"mean, t={t}")
        np.testing.assert_array_equal(got[1], expected[1], err_msg=f"logvar, t={t}")
        # the next tick's prior, prepared from this belief: for the right action (used) or a wrong one (redone)
        next_a = actions[t + 1, 0].numpy() if t + 1 < STEPS else a
        spread.prepare_prior(next_a if t % 3 else next_a + 1.0)

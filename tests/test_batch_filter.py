"""BatchBeliefFilter (f2c_core/batch_filter.py) against N one-stream NumpyBeliefFilters and MVSSM.step (Eq. 11)."""
from __future__ import annotations

import zlib

import numpy as np
import pytest
import torch

from f2c_core.batch_filter import BatchBeliefFilter
from f2c_core.fast_step import NumpyBeliefFilter
from tests.test_fast_step import ACTION_DIM, ATOL, VIEW_SETS, _model

STREAMS = 5
STEPS = 40


@pytest.mark.parametrize("views", ["bipedal", "single", "fifty"])
@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm", "none"])
def test_streams_match_one_stream_filters(views: str, transition: str) -> None:
    """Streams that start episodes at different steps, step subsets of rows (the vectorised env's auto-reset)
    and see all-missing steps give, stream by stream, what a one-stream filter gives."""
    model = _model(VIEW_SETS[views], transition, seed=zlib.crc32(f"b/{views}/{transition}".encode()) % 1000)
    batch = BatchBeliefFilter.from_model(model, STREAMS)
    singles = [NumpyBeliefFilter.from_model(model) for _ in range(STREAMS)]
    g = np.random.default_rng(11)
    V, d = batch.n_views, batch.d_max
    for t in range(STEPS):
        vec = (2.0 * g.standard_normal((STREAMS, V, d))).astype(np.float32)
        act = g.standard_normal((STREAMS, ACTION_DIM)).astype(np.float32)
        mask = g.random((STREAMS, V)) > 0.4
        mask[t % STREAMS] = False                      # one stream sees no view at all
        mean, logvar = batch.step(act, vec, mask)
        for i, f in enumerate(singles):
            m1, l1 = f.step(act[i], vec[i], mask[i])
            np.testing.assert_allclose(mean[i], m1, rtol=0, atol=ATOL, err_msg=f"mean t={t} stream {i}")
            np.testing.assert_allclose(logvar[i], l1, rtol=0, atol=ATOL, err_msg=f"logvar t={t} stream {i}")
        ended = np.flatnonzero(g.random(STREAMS) < 0.15)   # these streams end their episode and restart
        if len(ended):
            batch.reset(ended)
            mean, logvar = batch.step(act[ended], vec[ended], mask[ended], rows=ended)
            for j, i in enumerate(ended):
                singles[i].reset()
                m1, l1 = singles[i].step(act[i], vec[i], mask[i])
                np.testing.assert_allclose(mean[j], m1, rtol=0, atol=ATOL, err_msg=f"restart t={t} stream {i}")
                np.testing.assert_allclose(logvar[j], l1, rtol=0, atol=ATOL)
    np.testing.assert_allclose(batch.mean, np.stack([f.mean for f in singles]), rtol=0, atol=ATOL)


def test_first_step_is_torch_step_from_the_standard_prior() -> None:
    model = _model(VIEW_SETS["bipedal"], "mlp", seed=4)
    batch = BatchBeliefFilter.from_model(model, 3)
    g = torch.Generator().manual_seed(0)
    vec = torch.randn(3, 5, model.d_max, generator=g)
    mask = torch.tensor([[1, 1, 1, 1, 1], [0, 0, 0, 0, 0], [1, 0, 1, 0, 1]], dtype=torch.float32)
    with torch.inference_mode():
        ref = model.step(None, torch.zeros(3, ACTION_DIM), vec, mask=mask)
    mean, logvar = batch.step(np.zeros((3, ACTION_DIM), np.float32), vec.numpy(), mask.numpy())
    np.testing.assert_allclose(mean, ref.mean.numpy(), rtol=0, atol=ATOL)
    np.testing.assert_allclose(logvar, ref.logvar.numpy(), rtol=0, atol=ATOL)
    np.testing.assert_allclose(mean[1], 0.0, atol=ATOL)           # no view: the N(0, I) prior alone


def test_rejects_bad_arguments() -> None:
    model = _model(VIEW_SETS["single"], "mlp", seed=0)
    with pytest.raises(ValueError, match="n_streams"):
        BatchBeliefFilter.from_model(model, 0)


def test_clamp_hits_count_the_ticks_whose_mean_reached_the_limit() -> None:
    """Huge raw views drive the fused mean past +-MEAN_LIMIT: the clamp holds it there, and both filters count
    that tick (per stream for the batch), and only that one; an episode restart keeps the count."""
    from f2c_core.gaussian import MEAN_LIMIT

    model = _model(VIEW_SETS["bipedal"], "mlp", seed=4)
    one, batch = NumpyBeliefFilter.from_model(model), BatchBeliefFilter.from_model(model, 2)
    V, d = batch.n_views, batch.d_max
    calm, wild = np.zeros((2, V, d), np.float32), np.full((2, V, d), 1e9, np.float32)
    act = np.zeros((2, ACTION_DIM), np.float32)
    m, _ = batch.step(act, calm)
    m1, _ = one.step(act[0], calm[0])
    assert np.abs(m).max() < MEAN_LIMIT and one.clamp_hits == 0 and batch.clamp_hits.tolist() == [0, 0]
    m, _ = batch.step(act, np.stack([wild[0], calm[1]]))
    m1, _ = one.step(act[0], wild[0])
    assert np.abs(m[0]).max() == np.abs(m1).max() == MEAN_LIMIT
    assert one.clamp_hits == 1 and batch.clamp_hits.tolist() == [1, 0]
    one.reset()
    batch.reset()
    one.step(act[0], calm[0])
    batch.step(act, calm)
    assert one.clamp_hits == 1 and batch.clamp_hits.tolist() == [1, 0]

"""Per-view information and consistency gating (f2c_core/view_information.py, BeliefCore): without a graph.

The closed forms are checked against fusing again without the view (MVSSM.step with that view masked) and
torch's KL; the gated core against the filter fed the gated mask by hand; faults, recovery and diagnostics.
"""
from __future__ import annotations

import numpy as np
import pytest
import torch

from f2c_core.fast_step import NumpyBeliefFilter
from f2c_core.gaussian import kl_normal
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.view_information import leave_one_out_kl, prior_consistency
from f2c_core.views import ViewSpec
from f2c_ros.belief_core import BeliefCore, TorchBeliefFilter

VIEWS = [ViewSpec("angles", "real", size=5), ViewSpec("angular_speeds", "real", size=5),
         ViewSpec("contacts", "binary", size=2), ViewSpec("lidar", "real", size=10)]
NAMES = [v.name for v in VIEWS]
SIZE = {v.name: v.size for v in VIEWS}
A = 4
NS = 1_000_000_000
TICK = 20_000_000
T0 = 3 * NS


def _model(transition: str = "mlp", views=VIEWS, seed: int = 0) -> MVSSM:
    torch.manual_seed(seed)
    return MVSSM(views, A, ModelConfig(transition=transition, latent_dim=8, hidden_dim=32)).eval()


def _episode(n: int, seed: int = 0) -> tuple[list[dict[str, np.ndarray]], np.ndarray]:
    rng = np.random.default_rng(seed)
    obs = []
    for _ in range(n):
        o = {v: rng.normal(size=SIZE[v]).astype(np.float32) for v in NAMES}
        o["contacts"] = (o["contacts"] > 0).astype(np.float32)
        obs.append(o)
    return obs, rng.uniform(-1, 1, size=(n, A)).astype(np.float32)


def _run(core: BeliefCore, obs, actions, drop: dict[int, set[str]] | None = None):
    """Feed an episode through the core; returns per tick (mean, var, fused mask, information, consistency)."""
    out = []
    core.reset(start_ns=T0)
    for k, o in enumerate(obs):
        t = T0 + k * TICK
        for n in NAMES:
            if drop is None or n not in drop.get(k, set()):
                assert core.on_view(n, o[n], t, receive_ns=t, now_sim_ns=t) is None
        mean, var, fused = core.tick(t)
        out.append((mean, var, fused, core.information.copy(), core.consistency.copy()))
        assert core.on_action(actions[k], t) is None
    return out


def _torch_reference(model: MVSSM, obs, actions, masks):
    """MVSSM.step by hand with the given masks; for each tick also the beliefs fused without each view."""
    belief, rows = None, []
    with torch.no_grad():
        for k, o in enumerate(obs):
            vec, images = model.pack_views({n: torch.as_tensor(o[n])[None] for n in NAMES}, (1,))
            a = torch.as_tensor(actions[k - 1] if k else np.zeros(A, np.float32))[None]
            m = torch.as_tensor(masks[k], dtype=torch.float32)[None]
            new = model.step(belief, a, vec, images, m)
            without = {}
            for i, n in enumerate(NAMES):
                if masks[k][i]:
                    m2 = m.clone()
                    m2[0, i] = 0
                    without[n] = model.step(belief, a, vec, images, m2)
            rows.append((new, without))
            belief = new
    return rows


@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm", "none"])
def test_view_information_is_the_kl_to_the_belief_fused_without_the_view(transition):
    model = _model(transition)
    obs, actions = _episode(12)
    drop = {3: {"lidar"}, 4: {"lidar", "angles"}, 7: set(NAMES)}
    core = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, view_information=True)
    got = _run(core, obs, actions, drop)
    ref = _torch_reference(model, obs, actions, [g[2] for g in got])
    for k, ((mean, _var, fused, info, _), (new, without)) in enumerate(zip(got, ref)):
        np.testing.assert_allclose(mean, new.mean[0].numpy(), atol=1e-5)
        for i, n in enumerate(NAMES):
            if not fused[i]:
                assert info[i] == 0.0
                continue
            w = without[n]
            kl = kl_normal(new.mean, new.logvar, w.mean, w.logvar).item()
            assert info[i] == pytest.approx(kl, rel=2e-3, abs=1e-5), (k, n)
            assert info[i] >= 0
    assert core.health["lidar"].information == got[-1][3][NAMES.index("lidar")]
    assert got[7][3].sum() == 0                           # nothing fused, nothing contributed
    assert any(g[3].max() > 0.1 for g in got)             # the views do carry information


def test_leave_one_out_kl_by_hand():
    """One latent dimension, the prior N(0, 1) and one view N(2, 1/3): the fusion N(1.5, 1/4); without the view
    the prior: KL(N(1.5, 1/4) || N(0, 1)) = 0.5 (1/4 + 1.5^2 - 1 - ln 1/4)."""
    mean, prec = np.array([1.5]), np.array([4.0])
    info = leave_one_out_kl(mean, prec, np.array([[2.0], [9.0]]), np.array([[3.0], [1.0]]), np.array([True, False]))
    assert info[0] == pytest.approx(0.5 * (0.25 + 2.25 - 1 - np.log(0.25)))
    assert info[1] == 0.0
    # c_v: (2 - 0)^2 / (1/3 + 1) = 3
    assert prior_consistency(np.array([[2.0]]), np.array([[3.0]]), np.array([0.0]), np.array([1.0]))[0] == \
        pytest.approx(3.0)


def test_features_on_do_not_change_the_belief():
    """The two-phase tick (experts first, then fusion) gives exactly the one-phase beliefs."""
    for transition in ("mlp", "gru", "lstm"):
        model = _model(transition)
        obs, actions = _episode(10)
        drop = {2: {"lidar"}, 5: {"angles", "contacts"}}
        plain = _run(BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005), obs, actions, drop)
        both = _run(BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, view_information=True,
                               gate_thresholds={n: 1e30 for n in NAMES}), obs, actions, drop)
        for p, b in zip(plain, both):
            assert np.array_equal(p[0], b[0]) and np.array_equal(p[1], b[1]) and np.array_equal(p[2], b[2])


def _healthy_consistency(model, obs, actions) -> np.ndarray:
    core = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, view_information=True)
    c = np.array([g[4] for g in _run(core, obs, actions)])
    assert np.isnan(c[0]).all()                            # the first tick has no transition prior
    return c[1:]


@pytest.mark.parametrize("fault", ["stuck", "bias", "noise", "swap"])
def test_a_faulty_view_is_gated_counted_and_reported(fault):
    model = _model("gru")
    obs, actions = _episode(40)
    c = _healthy_consistency(model, obs, actions)
    li = NAMES.index("lidar")
    threshold = 1.5 * float(c[:, li].max())
    rng = np.random.default_rng(5)
    bad = [dict(o) for o in obs]
    for k in range(10, 40):                               # lidar faulty from tick 10 on
        x = obs[k]["lidar"].copy()
        if fault == "stuck":
            x[:] = 25.0
        elif fault == "bias":
            x += 30.0
        elif fault == "noise":
            x += rng.normal(scale=40.0, size=x.shape).astype(np.float32)
        else:
            x[[0, 9]] = x[[9, 0]] * 60.0                  # a swapped pair (scaled: random weights are smooth)
        bad[k]["lidar"] = x
    core = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005,
                      gate_thresholds={"lidar": threshold}, fault_after_s=0.2)
    got = _run(core, bad, actions)
    fused = np.array([g[2] for g in got])
    assert fused[:10].all()                               # healthy: never gated
    assert not fused[10:, li].any()                        # faulty: masked at every tick
    assert fused[:, [i for i in range(4) if i != li]].all()
    h = core.health["lidar"]
    assert h.inconsistent_ticks == 30 and h.present_ticks == 40 and h.missing_ticks == 0
    assert h.faulty                                       # 30 ticks x 20 ms >= 0.2 s
    st = {s.name: s for s in core.diagnostics(now_ns=T0 + 40 * TICK)}
    assert st["lidar"].level == "ERROR" and "faulty" in st["lidar"].message
    assert st["lidar"].values["inconsistent_ticks"] == "30" and st["lidar"].values["faulty"] == "true"
    assert st["angles"].level == "OK" and st["angles"].values["gate_threshold"] == "inf"
    # the gated beliefs are exactly the filter's with lidar masked from tick 10 on
    ref = _torch_reference(model, bad, actions, fused)
    for (mean, *_), (new, _) in zip(got, ref):
        np.testing.assert_allclose(mean, new.mean[0].numpy(), atol=1e-5)


def test_faulty_needs_fault_after_s_and_clears_on_a_consistent_tick():
    model = _model("mlp")
    obs, actions = _episode(30)
    c = _healthy_consistency(model, obs, actions)
    li = NAMES.index("lidar")
    bad = [dict(o) for o in obs]
    for k in range(10, 14):                              # 4 faulty ticks = 80 ms < fault_after_s
        bad[k]["lidar"] = obs[k]["lidar"] + 30.0
    core = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005,
                      gate_thresholds={"lidar": 1.5 * float(c[:, li].max())}, fault_after_s=0.1)
    got = _run(core, bad[:14], actions)
    assert [g[2][li] for g in got[10:]] == [False] * 4
    assert not core.health["lidar"].faulty               # 60 ms from the first inconsistent tick to the last
    core2 = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005,
                       gate_thresholds={"lidar": 1.5 * float(c[:, li].max())}, fault_after_s=0.06)
    _run(core2, bad[:14], actions)
    assert core2.health["lidar"].faulty
    _run(core2, obs[:3], actions)                        # a healthy episode: consistent again
    assert not core2.health["lidar"].faulty and core2.health["lidar"].inconsistent_since_ns is None


def test_gating_and_information_on_the_torch_filter_with_an_image_view():
    views = [ViewSpec("angles", "real", size=5), ViewSpec("cam", "image", shape=(3, 16, 16))]
    torch.manual_seed(1)
    model = MVSSM(views, A, ModelConfig(transition="lstm", latent_dim=8, hidden_dim=32)).eval()
    rng = np.random.default_rng(0)
    core = BeliefCore(views, TorchBeliefFilter(model), 0.015, 0.005, view_information=True,
                      gate_thresholds={"cam": 1e30})
    core.reset(start_ns=T0)
    belief = None
    for k in range(6):
        t = T0 + k * TICK
        x = rng.normal(size=5).astype(np.float32)
        img = rng.integers(0, 256, size=(3, 16, 16), dtype=np.uint8)
        core.on_view("angles", x, t, t, t)
        if k != 3:
            core.on_view("cam", img, t, t, t)
        mean, var, fused = core.tick(t)
        a = torch.zeros(1, A)
        with torch.no_grad():
            vec, images = model.pack_views({"angles": torch.as_tensor(x)[None],
                                            "cam": torch.as_tensor(img)[None]}, (1,))
            m = torch.tensor([[1.0, float(k != 3)]])
            new = model.step(belief, a, vec, images, m)
            for i in range(2):
                if fused[i]:
                    m2 = m.clone()
                    m2[0, i] = 0
                    w = model.step(belief, a, vec, images, m2)
                    kl = kl_normal(new.mean, new.logvar, w.mean, w.logvar).item()
                    assert core.information[i] == pytest.approx(kl, rel=2e-3, abs=1e-5)
        belief = new
        np.testing.assert_array_equal(mean, new.mean[0].numpy())
        assert fused.tolist() == [True, k != 3]
        core.on_action(np.zeros(A, np.float32), t)


def test_bad_gating_settings():
    model = _model()
    with pytest.raises(ValueError, match="views"):
        BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, gate_thresholds={"radar": 3.0})
    with pytest.raises(ValueError, match="> 0"):
        BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, gate_thresholds={"lidar": 0.0})


def test_observation_space_gating_uses_the_decoded_prior():
    """gate_space='observation': e_v = mean ((x - decode(prior mean)) / std)^2 (f2c_ros.virtual_views.predict),
    checked by hand; a view beyond its threshold is masked."""
    from f2c_core.view_information import innovation
    from f2c_ros.virtual_views import VirtualViews

    model = _model("mlp")
    obs, actions = _episode(8)
    vv = VirtualViews(model, ["lidar", "contacts"])
    seen = []

    def predictor(mean):
        seen.append(np.array(mean, np.float64))
        return vv.predict(mean)

    core = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, gate_space="observation",
                      predictor=predictor, gate_thresholds={"lidar": 1e30, "contacts": 1e30})
    got = _run(core, obs, actions)
    assert len(seen) == len(obs) - 1                     # not at the episode's first tick
    li, ci = NAMES.index("lidar"), NAMES.index("contacts")
    for k in range(1, len(obs)):
        pred = vv.predict(seen[k - 1])
        assert got[k][4][li] == pytest.approx(innovation(obs[k]["lidar"], *pred["lidar"]))
        assert got[k][4][ci] == pytest.approx(innovation(obs[k]["contacts"], pred["contacts"][0], 0.5))
        assert np.isnan(got[k][4][NAMES.index("angles")])   # not gated: not computed
    with torch.no_grad():
        rec = model.reconstruct(torch.as_tensor(seen[0], dtype=torch.float32)[None])
    for n in ("lidar", "contacts"):             # the numpy decoders = MVSSM.reconstruct up to float32 rounding
        np.testing.assert_allclose(vv.predict(seen[0])[n][0], rec[n][0].numpy(), atol=1e-5)
    # a threshold below every e_v masks the view at every tick after the first
    e = np.array([g[4][li] for g in got[1:]])
    core2 = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, gate_space="observation",
                       predictor=vv.predict, gate_thresholds={"lidar": float(e.min()) / 2})
    fused = np.array([g[2] for g in _run(core2, obs, actions)])
    assert fused[0].all() and not fused[1:, li].any()
    with pytest.raises(ValueError, match="predictor"):
        BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, gate_space="observation",
                   gate_thresholds={"lidar": 3.0})


def test_a_frozen_reading_is_masked_after_frozen_after_s():
    model = _model("mlp")
    obs, actions = _episode(30)
    li = NAMES.index("lidar")
    frozen = [dict(o) for o in obs]
    for k in range(10, 30):
        frozen[k]["lidar"] = obs[10]["lidar"].copy()     # stuck at tick 10's reading
    core = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, frozen_after_s={"lidar": 0.1},
                      fault_after_s=0.1)
    fused = np.array([g[2] for g in _run(core, frozen, actions)])
    # identical from tick 10 on: 0.1 s = 5 ticks later (tick 15) it is masked, and stays masked
    assert fused[:15, li].all() and not fused[15:, li].any()
    assert fused[:, [i for i in range(4) if i != li]].all()
    h = core.health["lidar"]
    assert h.inconsistent_ticks == 15 and h.frozen and h.faulty      # faulty 0.1 s after tick 15: tick 20 on
    st = {s.name: s for s in core.diagnostics(now_ns=T0 + 30 * TICK)}
    assert st["lidar"].level == "ERROR" and "frozen" in st["lidar"].message
    # a healthy episode: never masked (readings change every tick)
    fused = np.array([g[2] for g in _run(core, obs, actions)])
    assert fused.all() and not core.health["lidar"].frozen


def _late_run(core: BeliefCore, obs, actions, late: str, lag: int):
    """Feed an episode where ``late``'s message for tick k arrives only before tick k + lag is fused."""
    out = []
    core.reset(start_ns=T0)
    for k, o in enumerate(obs):
        t = T0 + k * TICK
        for n in NAMES:
            if n != late:
                assert core.on_view(n, o[n], t, receive_ns=t, now_sim_ns=t) is None
        if k >= lag:
            s = T0 + (k - lag) * TICK
            out_reason = core.on_view(late, obs[k - lag][late], s, receive_ns=t, now_sim_ns=t)
            # without history: a message for the last fused tick is accepted (inside its window) but never fused;
            # an older one is rejected late
            assert out_reason is (None if core.history_ns or lag == 1 else "late"), out_reason
        mean, var, fused = core.tick(t)
        out.append((mean, fused))
        assert core.on_action(actions[k], t) is None
    return out


@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm"])
@pytest.mark.parametrize("lag", [1, 2, 4])
def test_a_late_view_is_refiltered_into_its_tick(transition, lag):
    """lidar lag ticks late: with history the belief at tick k is the filter over ticks 0..k with the lidar present
    at every tick up to k - lag (its messages arrived) and absent after; without, absent at every tick."""
    model = _model(transition)
    obs, actions = _episode(14)
    li = NAMES.index("lidar")
    refilter = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, history_s=0.1)
    got = _late_run(refilter, obs, actions, "lidar", lag)
    for k in (lag, 7, 13):
        masks = np.ones((k + 1, len(NAMES)), bool)
        masks[max(0, k - lag + 1):, li] = False
        ref = _torch_reference(model, obs[:k + 1], actions, masks)
        np.testing.assert_allclose(got[k][0], ref[k][0].mean[0].numpy(), atol=2e-5, err_msg=f"tick {k}")
        assert not got[k][1][li]                          # what the tick itself fused: no lidar yet
    assert refilter.health["lidar"].late == 14 - lag
    assert refilter.refilters == 14 - lag and refilter.refiltered_steps == (14 - lag) * lag
    st = {s.name: s for s in refilter.diagnostics(now_ns=T0 + 14 * TICK)}
    assert st["lidar"].values["late_refiltered"] == str(14 - lag)
    assert st["lidar"].values["refiltered_steps"] == str((14 - lag) * lag)
    # without history: the late messages are rejected and the lidar is never fused
    masking = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005)
    plain = _late_run(masking, obs, actions, "lidar", lag)
    masks = np.ones((14, len(NAMES)), bool)
    masks[:, li] = False
    ref = _torch_reference(model, obs, actions, masks)
    np.testing.assert_allclose(plain[13][0], ref[13][0].mean[0].numpy(), atol=2e-5)
    assert masking.health["lidar"].rejected == ({} if lag == 1 else {"late": 14 - lag})


@pytest.mark.parametrize("transition", ["mlp", "lstm"])
def test_refiltering_reuses_the_kept_ticks_encodings_bit_for_bit(transition):
    """A re-filter step fuses the kept tick's expert rows again (TickRecord.encodings): nothing is encoded again
    (the late message was, once, on arrival), and the first re-filtered tick keeps its MLP prior (its belief did
    not change); the beliefs equal, bit for bit, those of a core that encodes every view and runs every prior
    again. For a lidar 2 ticks late: 4 encoder runs per tick (one per message) instead of 4 + 2 * 4, and one
    prior run per re-filter fewer for the MLP prior (the LSTM's must advance its state)."""
    model = _model(transition)
    obs, actions = _episode(14)
    runs, encodes, priors = [], [], []
    for cache in (True, False):
        core = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, history_s=0.1)
        core._cache_encodings = cache
        inner = core.filter.filter
        calls = {"encode": 0, "prior": 0}
        encode, prior = inner.encode_view, inner._run_prior

        def counted_encode(i, x, encode=encode, calls=calls):
            calls["encode"] += 1
            encode(i, x)

        def counted_prior(a, prior=prior, calls=calls):
            calls["prior"] += 1
            prior(a)

        inner.encode_view, inner._run_prior = counted_encode, counted_prior
        runs.append(_late_run(core, obs, actions, "lidar", 2))
        encodes.append(calls["encode"])
        priors.append(calls["prior"])
    for (m1, f1), (m2, f2) in zip(*runs):
        np.testing.assert_array_equal(m1, m2)
        np.testing.assert_array_equal(f1, f2)
    assert encodes[0] == 14 * 3 + 12, encodes         # each message encoded once: 3 on time, 12 late lidar scans
    assert encodes[1] > encodes[0] + 12 * 3, encodes    # without: every present view of both re-run ticks again
    assert priors[1] - priors[0] == (12 if transition == "mlp" else 0), priors


def test_history_limits_what_can_be_refiltered():
    model = _model("gru")
    obs, actions = _episode(12)
    core = BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), 0.015, 0.005, history_s=0.04)
    core.reset(start_ns=T0)
    for k in range(8):
        t = T0 + k * TICK
        for n in NAMES[:-1]:
            core.on_view(n, obs[k][n], t, t, t)
        core.tick(t)
        core.on_action(actions[k], t)
    last = T0 + 7 * TICK
    # window 15 ms + history 40 ms: ticks 5 (stamp 60 ms ago)... back to > last - 55 ms are kept
    assert [r.t_ns for r in core.history] == [T0 + k * TICK for k in (5, 6, 7)]
    assert core.on_view("lidar", obs[4]["lidar"], T0 + 4 * TICK, last, last) == "late"
    assert core.on_view("lidar", obs[5]["lidar"], T0 + 5 * TICK, last, last) is None
    assert core.history[0].mask[-1] and not core.history[1].mask[-1]
    # a new episode forgets the history: a late message of the old one changes nothing
    core.reset(start_ns=T0 + 8 * TICK)
    assert not core.history
    assert core.on_view("lidar", obs[6]["lidar"], T0 + 6 * TICK, last, last) is None
    assert core._dirty is None

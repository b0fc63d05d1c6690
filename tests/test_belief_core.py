"""BeliefCore (f2c_ros/belief_core.py): the belief node's logic without a ROS graph.

Window edges, validation (every rejection reason counted, never raised), headerless stamping, episodes and
resets, lockstep readiness, diagnostics, and the fused belief against NumpyBeliefFilter / MVSSM.step fed
the same views, masks and actions by hand.
"""
from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
import torch

from f2c_core.fast_step import NumpyBeliefFilter
from f2c_core.mvssm import MVSSM, Belief, ModelConfig
from f2c_core.views import ViewSpec
from f2c_ros.belief_core import (
    BeliefCore,
    NumpyFilterAdapter,
    TorchBeliefFilter,
    as_belief_filter,
    make_belief_filter,
)

VIEWS = [ViewSpec("angles", "real", size=5), ViewSpec("angular_speeds", "real", size=5),
         ViewSpec("hull_velocity", "real", size=2), ViewSpec("contacts", "binary", size=2),
         ViewSpec("lidar", "real", size=10)]
NAMES = [v.name for v in VIEWS]
SIZE = {v.name: v.size for v in VIEWS}
A = 4
NS = 1_000_000_000
TICK = 20_000_000          # 50 Hz
T0 = 5 * NS                # first tick of the tests (sim time need not start at 0)
WINDOW_S = 0.03
FUTURE_S = 0.005


def _model(transition: str = "mlp", seed: int = 0, views: list[ViewSpec] = VIEWS, **cfg) -> MVSSM:
    """Random weights and a nontrivial normalisation (binary views keep mean 0, std 1)."""
    torch.manual_seed(seed)
    model = MVSSM(views, A, ModelConfig(transition=transition, **cfg)).eval()
    with torch.no_grad():
        V, d = len(model.vector_views), model.d_max
        mean, std = torch.randn(V, d), 0.5 + torch.rand(V, d)
        for i, v in enumerate(model.vector_views):
            if v.kind == "binary":
                mean[i], std[i] = 0.0, 1.0
        model.set_normalization(mean, std)
    return model


@pytest.fixture(scope="module")
def model() -> MVSSM:
    return _model()


def _core(model: MVSSM, window_s: float = WINDOW_S, **kw) -> BeliefCore:
    return BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), window_s, FUTURE_S, **kw)


def _values(rng: np.random.Generator, name: str) -> np.ndarray:
    x = rng.normal(size=SIZE[name]).astype(np.float32)
    return (x > 0).astype(np.float32) if name == "contacts" else x


def _send_all(core: BeliefCore, t: int, rng: np.random.Generator, names=NAMES) -> dict[str, np.ndarray]:
    sent = {}
    for n in names:
        sent[n] = _values(rng, n)
        assert core.on_view(n, sent[n], t, receive_ns=t, now_sim_ns=t) is None
    return sent


# ---------------------------------------------------------------------------------------------- construction
def test_filter_adapters(model):
    f = NumpyBeliefFilter.from_model(model)
    assert isinstance(as_belief_filter(f), NumpyFilterAdapter)
    assert isinstance(make_belief_filter(model), NumpyFilterAdapter)
    assert isinstance(as_belief_filter(model), NumpyFilterAdapter)
    with pytest.raises(TypeError, match="not a belief filter"):
        as_belief_filter(object())


@pytest.mark.parametrize("kw, match", [
    ({"window_s": 0.0}, "window_s"), ({"window_s": float("nan")}, "window_s"),
    ({"max_future_s": -1.0}, "max_future_s"), ({"waited_views": ["camera"]}, "waited_views"),
])
def test_bad_construction(model, kw, match):
    args = {"window_s": WINDOW_S, "max_future_s": FUTURE_S}
    args.update(kw)
    extra = {k: v for k, v in args.items() if k not in ("window_s", "max_future_s")}
    with pytest.raises(ValueError, match=match):
        BeliefCore(VIEWS, NumpyBeliefFilter.from_model(model), args["window_s"], args["max_future_s"], **extra)


def test_view_order_must_match_the_filter(model):
    with pytest.raises(ValueError, match="differ"):
        BeliefCore(VIEWS[::-1], NumpyBeliefFilter.from_model(model), WINDOW_S, FUTURE_S)


# ---------------------------------------------------------------------------------------------- window
WINDOW_EDGES = {
    "at_t": (lambda t, w: t, True),                            # stamp == t: included
    "just_inside": (lambda t, w: t - w + 1, True),
    "at_t_minus_window": (lambda t, w: t - w, False),          # stamp == t - window: excluded
    "just_outside": (lambda t, w: t - w - 1, False),
    "ahead_within_tolerance": (lambda t, w: t + 4_000_000, False),  # accepted (max_future 5 ms), not yet present
}


@pytest.mark.parametrize("window_s", [0.01, 0.03, 0.05])
@pytest.mark.parametrize("case", list(WINDOW_EDGES))
def test_window_edges(model, window_s, case):
    stamp_of, present = WINDOW_EDGES[case]
    core = _core(model, window_s)
    t = T0 + 10 * TICK
    stamp = stamp_of(t, int(round(window_s * NS)))
    assert core.on_view("lidar", np.zeros(10), stamp, receive_ns=0, now_sim_ns=t) is None
    _, _, mask = core.tick(t)
    assert mask[NAMES.index("lidar")] == present
    assert mask.sum() == int(present)
    assert core.health["lidar"].missing_ticks == (0 if present else 1)
    assert core.health["lidar"].present_ticks == (1 if present else 0)


def test_window_uses_the_newest_message_only(model):
    core = _core(model)
    t = T0
    core.on_view("angles", np.ones(5), t - 25_000_000, 0, t)
    core.on_view("angles", np.full(5, 2.0), t - 1_000_000, 0, t)      # newer: replaces the buffered one
    _, _, mask = core.tick(t)
    assert mask[0]
    assert core.health["angles"].age_s == pytest.approx(0.001)
    # the previous tick's message stays present while inside the window (0.03 s > one 0.02 s tick)
    _, _, mask = core.tick(t + TICK)
    assert mask[0]
    _, _, mask = core.tick(t + 2 * TICK)
    assert not mask[0]


# ---------------------------------------------------------------------------------------------- rejections
def _prep_buffered(core: BeliefCore, view: str, t: int) -> np.ndarray:
    good = np.arange(SIZE[view], dtype=np.float32)
    assert core.on_view(view, good, t, 0, t) is None
    return good


REJECTIONS = [
    # (case, view, values, stamp relative to t (None = headerless), now_sim known?, tick first?, reason)
    ("wrong_length_short", "angles", np.zeros(4), 1, True, False, "wrong_length"),
    ("wrong_length_long", "lidar", np.zeros(11), 1, True, False, "wrong_length"),
    ("wrong_length_empty", "contacts", np.zeros(0), 1, True, False, "wrong_length"),
    ("nan", "angles", [0, 0, math.nan, 0, 0], 1, True, False, "non_finite"),
    ("inf", "hull_velocity", [math.inf, 0], 1, True, False, "non_finite"),
    ("minus_inf", "lidar", [0] * 9 + [-math.inf], 1, True, False, "non_finite"),
    ("float32_overflow", "hull_velocity", [1e300, 0.0], 1, True, False, "non_finite"),
    ("caller_encoding", "lidar", "wrong_encoding", 1, True, False, "wrong_encoding"),
    ("caller_empty_reason", "lidar", "", 1, True, False, "malformed"),
    ("strings", "hull_velocity", ["a", "b"], 1, True, False, "malformed"),
    ("none", "angles", None, 1, True, False, "malformed"),
    ("object", "angles", object(), 1, True, False, "malformed"),
    ("ragged", "hull_velocity", [[1.0], [1.0, 2.0]], 1, True, False, "malformed"),
    ("complex", "hull_velocity", np.zeros(2, complex), 1, True, False, "malformed"),
    ("future", "angles", np.zeros(5), int(FUTURE_S * NS) + 1, True, False, "future"),
    ("far_future", "angles", np.zeros(5), 10 * NS, True, False, "future"),
    ("duplicate", "angles", np.ones(5), 0, True, False, "duplicate"),
    ("out_of_order", "angles", np.ones(5), -TICK // 2, True, False, "out_of_order"),
    ("late", "angles", np.ones(5), -int(WINDOW_S * NS), True, True, "late"),
    ("very_late", "angles", np.ones(5), -NS, True, True, "late"),
    ("headerless_duplicate", "contacts", np.ones(2), None, True, False, "duplicate"),
    ("headerless_no_clock", "contacts", np.ones(2), None, False, False, "no_clock"),
    ("negative_stamp", "angles", np.ones(5), "negative", True, False, "bad_stamp"),
]


@pytest.mark.parametrize("case, view, values, rel, clock, tick_first, reason", REJECTIONS,
                         ids=[r[0] for r in REJECTIONS])
def test_rejections_are_counted_never_raised(model, case, view, values, rel, clock, tick_first, reason):
    core = _core(model)
    t = T0 + 3 * TICK
    good = _prep_buffered(core, view, t)                 # a valid message at t is buffered first
    if tick_first:
        core.tick(t)
    if rel is None:
        stamp = None
    elif rel == "negative":
        stamp = -5
    else:
        stamp = t + rel
    now = t if clock else None
    got = core.on_view(view, values, stamp, receive_ns=1, now_sim_ns=now)
    assert got == reason
    h = core.health[view]
    assert h.rejected == {reason: 1} and h.received == 2 and h.accepted == 1
    assert h.last_rejection == reason
    # the buffered message is untouched: still present at t with its values
    _, _, mask = core.tick(t)
    assert mask[NAMES.index(view)]
    np.testing.assert_array_equal(core._buf[NAMES.index(view)], good)
    # and the rejection shows in the diagnostics
    st = {s.name: s for s in core.diagnostics(2)}[view]
    assert st.values[f"rejected_{reason}"] == "1" and st.values["rejected"] == "1"
    assert st.level == "WARN" and reason in st.message


def test_future_tolerance_is_inclusive(model):
    core = _core(model)
    assert core.on_view("angles", np.zeros(5), T0 + int(FUTURE_S * NS), 0, T0) is None


def test_future_is_not_checked_without_a_clock(model):
    core = _core(model)
    assert core.on_view("angles", np.zeros(5), T0 + 100 * NS, 0, None) is None


def test_unknown_view(model):
    core = _core(model)
    assert core.on_view("camera", np.zeros(3), T0, 0, T0) == "unknown_view"
    assert core.on_view("camera", np.zeros(3), T0, 0, T0) == "unknown_view"
    assert core.unknown_views == {"camera": 2}
    assert all(h.received == 0 for h in core.health.values())


@pytest.mark.parametrize("values", [[1, 2, 3, 4, 5], np.arange(5, dtype=np.float64), np.arange(5, dtype=np.int32),
                                    np.arange(5, dtype=np.float32).reshape(1, 5), (1.0, 2.0, 3.0, 4.0, 5.0)])
def test_accepts_any_numeric_array_like(model, values):
    core = _core(model)
    assert core.on_view("angles", values, T0, 0, T0) is None
    np.testing.assert_array_equal(core._buf[0], np.arange(1, 6, dtype=np.float32) if isinstance(values, (list, tuple))
                                  else np.asarray(values, np.float32).reshape(-1))


def test_array_from_ros_message_buffers(model):
    import array

    core = _core(model)
    assert core.on_view("lidar", array.array("f", range(10)), T0, 0, T0) is None


# ---------------------------------------------------------------------------------------------- headerless
def test_headerless_messages_are_stamped_with_sim_time(model):
    core = _core(model)
    t = T0
    assert core.on_view("contacts", [1.0, 0.0], None, 0, now_sim_ns=t) is None
    assert core._stamp[NAMES.index("contacts")] == t
    _, _, mask = core.tick(t)
    assert mask[NAMES.index("contacts")] and core.health["contacts"].age_s == 0.0
    # next tick: a new headerless message is stamped with the new sim time
    assert core.on_view("contacts", [0.0, 1.0], None, 0, now_sim_ns=t + TICK) is None
    assert core._stamp[NAMES.index("contacts")] == t + TICK


# ---------------------------------------------------------------------------------------------- fusion
def test_all_missing_first_tick_is_the_standard_normal_prior(model):
    core = _core(model)
    mean, var, mask = core.tick(T0)
    assert not mask.any()
    np.testing.assert_allclose(mean, 0.0, atol=1e-7)
    np.testing.assert_allclose(var, 1.0, rtol=1e-5)
    assert mean.dtype == np.float32 and var.dtype == np.float64


@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm"])
def test_all_missing_tick_is_the_prior_prediction(transition):
    model = _model(transition, seed=3)
    core = _core(model)
    ref = NumpyBeliefFilter.from_model(model)
    rng = np.random.default_rng(0)
    sent = _send_all(core, T0, rng)
    mean, var, _ = core.tick(T0)
    vec, m = ref.pack(sent)
    ref.step(np.zeros(A, np.float32), vec, m)
    a = rng.uniform(-1, 1, A).astype(np.float32)
    core.on_action(a, T0)
    prev_mean = mean
    for k in (1, 2, 3):                              # ticks with nothing in the window
        mean, var, mask = core.tick(T0 + (k + 1) * TICK)
        assert not mask.any()
        vec, m = ref.pack({})
        r_mean, r_lv = ref.step(a, vec, m)
        np.testing.assert_array_equal(mean, r_mean)
        np.testing.assert_array_equal(var, np.exp(r_lv.astype(np.float64)))
        # the prior expert alone, computed by MVSSM.transition from the belief mean of the last fused tick (T0;
        # the GRU / LSTM state starts at zeros after the N(0, I) first step); fusing no view leaves it as it is (Eq. 11)
        if k == 1:
            with torch.no_grad():
                mu0, lv0, _ = model.transition(torch.as_tensor(prev_mean)[None], torch.as_tensor(a)[None], None)
            np.testing.assert_allclose(mean, mu0[0].numpy(), rtol=1e-5, atol=1e-6)
            np.testing.assert_allclose(var, np.exp(lv0[0].numpy().astype(np.float64)), rtol=1e-5)
            assert not np.allclose(mean, 0.0, atol=1e-3)          # not the N(0, I) prior of an episode start


def _reference_masks(sent_stamps: dict[str, int | None], t: int, w: int) -> dict[str, bool]:
    return {n: s is not None and t - w < s <= t for n, s in sent_stamps.items()}


@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm", "none"])
@pytest.mark.parametrize("window_s", [0.01, 0.03, 0.05])
@pytest.mark.parametrize("p_drop", [0.0, 0.3, 0.8])
def test_episode_matches_the_filter_fed_by_hand(transition, window_s, p_drop):
    """The core over two episodes (views dropped at random, actions answering each tick, a reset in the
    middle) equals NumpyBeliefFilter fed the window's views/masks and a_{t-1} by hand, bit for bit."""
    model = _model(transition, seed=11)
    core = _core(model, window_s)
    ref = NumpyBeliefFilter.from_model(model)
    rng = np.random.default_rng(zlib.crc32(repr((transition, window_s, p_drop)).encode()))
    w = int(round(window_s * NS))
    last = {n: None for n in NAMES}
    last_vals: dict[str, np.ndarray] = {}
    prev = np.zeros(A, np.float32)
    T, reset_at = 40, 23
    for k in range(T):
        t = T0 + k * TICK
        if k == reset_at:
            core.reset(start_ns=t)
            ref.reset()
            prev = np.zeros(A, np.float32)
            last = {n: None for n in NAMES}
        for n in NAMES:
            if rng.random() >= p_drop:
                x = _values(rng, n)
                stamp = None if n == "contacts" else t
                assert core.on_view(n, x, stamp, receive_ns=k, now_sim_ns=t) is None
                last[n], last_vals[n] = t, x
        mean, var, mask = core.tick(t)
        present = _reference_masks(last, t, w)
        assert mask.tolist() == [present[n] for n in NAMES]
        vec, m = ref.pack({n: last_vals[n] for n in NAMES if present[n]})
        r_mean, r_lv = ref.step(prev, vec, m)
        np.testing.assert_array_equal(mean, r_mean)
        np.testing.assert_array_equal(var, np.exp(r_lv.astype(np.float64)))
        a = rng.uniform(-1.5, 1.5, A)                 # the policy's answer (the core clips to [-1, 1])
        assert core.on_action(a, t) is None
        prev = np.clip(a, -1, 1).astype(np.float32)
    assert core.ticks == T and core.episodes == 1
    total = sum(core.health[n].missing_ticks + core.health[n].present_ticks for n in NAMES)
    assert total == T * len(NAMES)


@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm"])
def test_explicit_prev_action_overrides_the_kept_one(transition):
    model = _model(transition, seed=2)
    core, ref = _core(model), NumpyBeliefFilter.from_model(model)
    rng = np.random.default_rng(1)
    sent = _send_all(core, T0, rng)
    core.tick(T0)
    ref.step(np.zeros(A, np.float32), *ref.pack(sent))
    core.on_action(np.ones(A), T0)
    sent = _send_all(core, T0 + TICK, rng)
    a = np.array([0.1, -0.2, 0.3, -0.4], np.float32)
    mean, _, _ = core.tick(T0 + TICK, prev_action=a)
    np.testing.assert_array_equal(mean, ref.step(a, *ref.pack(sent))[0])


@pytest.mark.parametrize("transition", ["mlp", "gru", "lstm"])
def test_torch_filter_matches_mvssm_step_with_an_image_view(transition):
    """TorchBeliefFilter carries the whole belief between ticks: the recurrent state of a GRU / LSTM prior too."""
    views = VIEWS[:2] + [ViewSpec("cam", "image", shape=(3, 16, 16))] + VIEWS[2:]
    model = _model(transition, seed=5, views=views, latent_dim=8, hidden_dim=16, image_channels=4)
    filt = make_belief_filter(model)
    assert isinstance(filt, TorchBeliefFilter)
    core = BeliefCore(views, filt, 0.01, FUTURE_S)      # window < one tick: a skipped view is masked
    rng = np.random.default_rng(3)
    belief = None
    prev = torch.zeros(1, A)
    for k in range(6):
        t = T0 + k * TICK
        sent = {}
        for v in views:
            if rng.random() < 0.25:
                continue
            x = (rng.integers(0, 256, v.shape, dtype=np.uint8) if v.kind == "image" else _values(rng, v.name))
            assert core.on_view(v.name, x, t, 0, t) is None
            sent[v.name] = x
        mean, var, mask = core.tick(t)
        assert mask.tolist() == [v.name in sent for v in views]
        with torch.inference_mode():
            obs = {n: (x[None] if n == "cam" else x) for n, x in sent.items()}
            vec, images = model.pack_views(obs, (1,))
            belief = model.step(belief, prev, vec, images, torch.as_tensor(mask[None], dtype=torch.float32))
        np.testing.assert_allclose(mean, belief.mean[0].numpy(), atol=1e-6)
        np.testing.assert_allclose(var, belief.logvar[0].exp().double().numpy(), rtol=1e-5)
        a = rng.uniform(-1, 1, A).astype(np.float32)
        core.on_action(a, t)
        prev = torch.as_tensor(a)[None]
        assert isinstance(belief, Belief)


@pytest.mark.parametrize("image, reason", [
    ("wrong_encoding", "wrong_encoding"),
    (np.zeros((3, 16, 15), np.uint8), "wrong_shape"),
    (np.full((3, 16, 16), np.nan, np.float32), "non_finite"),
    (np.zeros(3 * 16 * 16, np.uint8), None),              # flat, right size: reshaped to [C, H, W]
    (np.ones((3, 16, 16), np.float64) * 0.5, None),
])
def test_image_validation(image, reason):
    views = [ViewSpec("cam", "image", shape=(3, 16, 16)), VIEWS[0]]
    model = _model("mlp", seed=6, views=views, latent_dim=4, hidden_dim=8, image_channels=2)
    core = BeliefCore(views, model, WINDOW_S, FUTURE_S)
    assert core.on_view("cam", image, T0, 0, T0) == reason
    if reason is None:
        assert core._buf[0].shape == (3, 16, 16)
        _, _, mask = core.tick(T0)
        assert mask[0]


# ---------------------------------------------------------------------------------------------- actions
@pytest.mark.parametrize("action, reason", [
    (np.zeros(3), "wrong_length"), ([0, 0, math.nan, 0], "non_finite"), ("oops", "oops"), (None, "malformed"),
    (["a", "b", "c", "d"], "malformed"), (object(), "malformed"),
])
def test_bad_actions_are_rejected(model, action, reason):
    core = _core(model)
    core.on_action(np.full(A, 0.5), T0)
    assert core.on_action(action, T0 + TICK) == reason
    assert core.action_rejected == {reason: 1}
    np.testing.assert_array_equal(core.prev_action, np.full(A, 0.5, np.float32))


def test_action_clip_order_and_reset(model):
    core = _core(model)
    assert core.on_action([2.0, -3.0, 0.5, 1.0], T0 + TICK) is None
    np.testing.assert_array_equal(core.prev_action, [1.0, -1.0, 0.5, 1.0])
    assert core.on_action(np.zeros(A), T0) == "out_of_order"
    core.tick(T0 + 2 * TICK)
    core.reset()                                        # service reset: zeros, answers up to the last tick ignored
    np.testing.assert_array_equal(core.prev_action, np.zeros(A))
    assert core.on_action(np.ones(A), T0 + 2 * TICK) == "previous_episode"
    assert core.on_action(np.ones(A), T0 + 3 * TICK) is None
    unclipped = _core(model, action_clip=None)
    unclipped.on_action([2.0, -3.0, 0.5, 1.0], T0)
    np.testing.assert_array_equal(unclipped.prev_action, [2.0, -3.0, 0.5, 1.0])


# ---------------------------------------------------------------------------------------------- reset / time
def test_reset_restarts_the_filter(model):
    core = _core(model)
    rng = np.random.default_rng(4)
    for k in range(5):
        _send_all(core, T0 + k * TICK, rng)
        core.tick(T0 + k * TICK)
        core.on_action(rng.uniform(-1, 1, A), T0 + k * TICK)
    start = T0 + 5 * TICK
    core.on_view("angles", np.ones(5), start - TICK // 2, 0, start)   # from the old episode: dropped at reset
    sent = _send_all(core, start, rng, names=NAMES[1:])
    core.reset(start_ns=start)
    assert core.episodes == 1 and core.ticks_in_episode == 0
    mean, var, mask = core.tick(start)
    assert mask.tolist() == [False, True, True, True, True]
    fresh = NumpyBeliefFilter.from_model(model)
    r_mean, r_lv = fresh.step(np.zeros(A, np.float32), *fresh.pack(sent))
    np.testing.assert_array_equal(mean, r_mean)
    assert core.on_action(np.ones(A), start - TICK) == "previous_episode"


def test_a_late_start_of_the_first_fused_tick_is_adopted(model):
    """The start of episode 0 arrives after its first tick was fused (the views were faster): that tick already
    used N(0, I), so nothing resets and the next tick equals a filter reset at the start. A late start after two
    fused ticks cannot be adopted: the belief resets from the next tick."""
    core = _core(model)
    rng = np.random.default_rng(8)
    ref = NumpyBeliefFilter.from_model(model)
    a = np.zeros(A, np.float32)
    for k in range(3):
        t = T0 + k * TICK
        sent = _send_all(core, t, rng)
        mean, _, _ = core.tick(t)
        r_mean, _ = ref.step(a, *ref.pack(sent))
        np.testing.assert_array_equal(mean, r_mean)
        if k == 0:
            assert core.start_after_fused(T0)                 # adopted: no reset, episode known
            assert core.episodes == 1 and core.episode_start_ns == T0 and core.ticks_in_episode == 1
        a = rng.uniform(-1, 1, A).astype(np.float32)
        assert core.on_action(a, t) is None
    assert core.on_action(np.ones(A), T0 - TICK) == "previous_episode"
    assert not core.start_after_fused(T0 + 2 * TICK)          # three ticks fused since: reset instead
    assert core.episodes == 2 and core.ticks_in_episode == 0


def test_service_reset_keeps_buffered_messages(model):
    core = _core(model)
    rng = np.random.default_rng(5)
    first = _send_all(core, T0, rng)
    core.tick(T0)
    core.on_action(rng.uniform(-1, 1, A), T0)
    core.reset()
    assert core.episodes == 1 and core.ticks_in_episode == 0
    np.testing.assert_array_equal(core.prev_action, np.zeros(A))
    sent = _send_all(core, T0 + TICK, rng, names=NAMES[:2])
    mean, var, mask = core.tick(T0 + TICK)
    assert mask.all()                                   # the other three from T0 are still inside the window
    # the belief restarted: the N(0, I) prior fused with the new views and the three buffered ones, exactly
    views = {**first, **sent}
    fresh = NumpyBeliefFilter.from_model(model)
    r_mean, r_lv = fresh.step(np.zeros(A, np.float32), *fresh.pack(views))
    np.testing.assert_array_equal(mean, r_mean)
    np.testing.assert_array_equal(var, np.exp(r_lv.astype(np.float64)))
    # without the reset the same tick differs (the prior from the T0 belief): the check can tell them apart
    kept = NumpyBeliefFilter.from_model(model)
    kept.step(np.zeros(A, np.float32), *kept.pack(first))
    k_mean, _ = kept.step(np.zeros(A, np.float32), *kept.pack(views))
    assert not np.allclose(k_mean, r_mean, atol=1e-4)


def test_time_going_back_forgets_the_old_timeline(model):
    core = _core(model)
    rng = np.random.default_rng(6)
    _send_all(core, T0, rng)
    core.tick(T0)
    # the sim restarted at time 0: without the jump these would be rejected as late
    _, _, mask = core.tick(TICK)
    assert not mask.any() and core.time_jumps == 1
    assert core.on_view("angles", np.zeros(5), TICK, 0, TICK) is None
    core2 = _core(model)
    _send_all(core2, T0, rng)
    core2.tick(T0)
    core2.reset(start_ns=0)                             # an episode starting before the last tick: also a jump
    assert core2.time_jumps == 1
    assert core2.on_view("angles", np.zeros(5), 0, 0, 0) is None


# ---------------------------------------------------------------------------------------------- lockstep
def test_lockstep_readiness_and_a_dead_sensor(model):
    core = _core(model)
    rng = np.random.default_rng(7)
    t = T0
    assert core.waiting_for(t) == NAMES                 # at start every view is expected
    _send_all(core, t, rng, names=NAMES[:-1])
    assert core.waiting_for(t) == ["lidar"] and not core.ready(t)
    core.tick(t)                                        # the node's wait_s ran out: lidar masked
    core.on_action(np.zeros(A), t)
    t += TICK
    assert core.waiting_for(t) == NAMES[:-1]            # lidar is not waited for any more
    _send_all(core, t, rng, names=NAMES[:-1])
    assert core.ready(t)
    core.tick(t)
    assert not core.ready(t + TICK)                     # the action answering t has not arrived
    assert core.waiting_for(t + TICK) == NAMES[:-1] + ["action"]
    core.on_action(np.zeros(A), t)
    t += TICK
    _send_all(core, t, rng)                             # lidar is back: expected again
    assert core.ready(t)
    core.tick(t)
    t += TICK
    assert core.waiting_for(t) == NAMES + ["action"]    # the action answering t - TICK is missing too
    core.on_action(np.zeros(A), t - TICK)
    _send_all(core, t, rng)
    assert core.ready(t)


def test_a_dead_policy_is_waited_for_once(model):
    core = _core(model)
    rng = np.random.default_rng(8)
    for k in range(2):
        _send_all(core, T0 + k * TICK, rng)
        core.tick(T0 + k * TICK)
        core.on_action(np.zeros(A), T0 + k * TICK)
    t = T0 + 2 * TICK
    _send_all(core, t, rng)
    core.tick(t)                                        # no action answers this tick: the policy died
    t += TICK
    _send_all(core, t, rng)
    assert core.waiting_for(t) == ["action"]
    core.tick(t)                                        # timed out once
    t += TICK
    _send_all(core, t, rng)
    assert core.ready(t)


def test_announced_skips_end_the_wait_and_keep_the_view_expected(model):
    """A sensor that skips a tick on purpose announces it (on_skip): the tick is ready at once, the view is
    masked exactly as without the skip, and it is waited for at the next tick (never raced)."""
    core = _core(model, window_s=0.015)                 # below one tick: only the tick's own message counts
    rng = np.random.default_rng(11)
    t = T0
    _send_all(core, t, rng, names=NAMES[:3])
    assert core.waiting_for(t) == ["contacts", "lidar"]
    assert core.on_skip("contacts", t, now_sim_ns=t) is None
    assert core.waiting_for(t) == ["lidar"]
    assert core.on_skip("lidar", t, now_sim_ns=t) is None
    assert core.ready(t)
    _, _, mask = core.tick(t)
    assert mask.tolist() == [True, True, True, False, False]
    assert core.health["lidar"].missing_ticks == 1 and core.health["lidar"].skips == 1
    core.on_action(np.zeros(A), t)
    t += TICK
    assert core.waiting_for(t) == NAMES                 # the skipped views are still expected
    _send_all(core, t, rng, names=NAMES[:-1])
    assert core.waiting_for(t) == ["lidar"]             # lidar's reading for this tick is on its way: wait
    _send_all(core, t, rng, names=["lidar"])
    assert core.ready(t)
    assert core.tick(t)[2].all()
    core.on_action(np.zeros(A), t)
    t += TICK
    _send_all(core, t, rng, names=NAMES[:-1])           # lidar neither sends nor announces: the old rule
    assert core.waiting_for(t) == ["lidar"]
    core.tick(t)                                        # (the node's wait_s ran out)
    core.on_action(np.zeros(A), t)
    t += TICK
    assert core.waiting_for(t) == NAMES[:-1]
    assert core.on_skip("lidar", t, now_sim_ns=t) is None   # a skip proves its sensor alive: expected again
    assert core.waiting_for(t) == NAMES[:-1]            # (answered for this tick by the skip)
    _send_all(core, t, rng, names=NAMES[:-1])
    core.tick(t)
    assert core.waiting_for(t + TICK) == NAMES + ["action"]


def test_a_skip_never_changes_what_is_present(model):
    """Window above one tick: the previous message is still inside it at a skipped tick and is fused as before;
    the skip only ends the wait (and keeps the view expected, unlike a stale message without one)."""
    with_skip, without = _core(model), _core(model)      # WINDOW_S = 0.03 > one tick
    for core in (with_skip, without):
        _send_all(core, T0, np.random.default_rng(12))
        core.tick(T0)
        core.on_action(np.zeros(A), T0)
        _send_all(core, T0 + TICK, np.random.default_rng(13), names=NAMES[:-1])
    assert with_skip.on_skip("lidar", T0 + TICK, now_sim_ns=T0 + TICK) is None
    assert with_skip.ready(T0 + TICK) and not without.ready(T0 + TICK)
    a, b = with_skip.tick(T0 + TICK), without.tick(T0 + TICK)
    assert a[2].all() and b[2].all()                    # lidar present (its T0 message) either way
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert "lidar" in with_skip.waiting_for(T0 + 2 * TICK) and "lidar" not in without.waiting_for(T0 + 2 * TICK)


@pytest.mark.parametrize("view, stamp, clock, tick_first, reason", [
    ("radar", T0, T0, False, "unknown_view"),
    ("lidar", -1, T0, False, "bad_stamp"),
    ("lidar", T0 + TICK, T0, False, "future"),
    ("lidar", T0 - 2 * TICK, T0, True, "late"),
    ("lidar", None, None, False, "no_clock"),
])
def test_bad_skips_are_ignored(model, view, stamp, clock, tick_first, reason):
    core = _core(model)
    if tick_first:
        _send_all(core, T0, np.random.default_rng(14))
        core.tick(T0)
        core.on_action(np.zeros(A), T0)
    assert core.on_skip(view, stamp, now_sim_ns=clock) == reason
    assert "lidar" in core.waiting_for(T0 + TICK)       # nothing answered
    if view == "lidar":
        assert core.health["lidar"].skips_ignored == 1 and core.health["lidar"].skips == 0
    else:
        assert core.unknown_views == {"radar": 1}
    assert core.on_skip("lidar", None, now_sim_ns=T0 + TICK) is None   # headerless: the current sim time
    assert "lidar" not in core.waiting_for(T0 + TICK)


def test_slow_sensors_are_not_waited_for(model):
    core = _core(model, waited_views=NAMES[:-1])
    assert "lidar" not in core.waiting_for(T0)


def test_stale_message_only_stops_the_wait(model):
    core = _core(model)
    rng = np.random.default_rng(9)
    _send_all(core, T0, rng)
    core.tick(T0)
    _send_all(core, T0 + TICK, rng, names=NAMES[:-1])  # lidar's T0 message is still inside the window
    assert core.waiting_for(T0 + TICK) == ["lidar"]
    _, _, mask = core.tick(T0 + TICK)
    assert mask.all()                                   # present (stale) ...
    assert "lidar" not in core.waiting_for(T0 + 2 * TICK)   # ... but not waited for any more


@pytest.mark.parametrize("history_s", [0.0, 0.1])
def test_a_sensor_one_tick_late_stops_being_waited_for(model, history_s):
    """A lidar whose reading of tick k comes once tick k + 1 starts (``latency_s`` = one tick, the window
    shorter than a tick, so the message is accepted but never inside a window): after LATE_AFTER such
    messages lockstep no longer waits for it; one message in time makes it expected again."""
    from f2c_ros.belief_core import LATE_AFTER
    core = _core(model, window_s=0.015, history_s=history_s)
    rng = np.random.default_rng(21)
    waited = []
    for k in range(6):
        t = T0 + k * TICK
        _send_all(core, t, rng, names=NAMES[:-1])
        if k:
            assert core.on_view("lidar", _values(rng, "lidar"), t - TICK, receive_ns=t, now_sim_ns=t) is None
        waited.append("lidar" in core.waiting_for(t))
        core.tick(t)                                    # (the node's wait_s ran out where lidar was waited for)
        core.on_action(np.zeros(A), t)
    assert waited == [True] * LATE_AFTER + [False] * (6 - LATE_AFTER)   # tick 0 and the first LATE_AFTER - 1 after
    t = T0 + 6 * TICK
    _send_all(core, t, rng)                             # lidar in time again
    core.tick(t)
    core.on_action(np.zeros(A), t)
    assert "lidar" in core.waiting_for(t + TICK)


def test_a_late_sensor_at_half_the_tick_rate_stays_unwaited_through_its_skips(model):
    """A 25 Hz lidar one tick late: its reading of tick 2j comes during tick 2j + 1, and it announces a skip for
    every odd tick. Once it is late, the skips do not make lockstep wait for it again."""
    from f2c_ros.belief_core import LATE_AFTER
    core = _core(model, window_s=0.015)
    rng = np.random.default_rng(23)
    waited = []
    for k in range(10):
        t = T0 + k * TICK
        _send_all(core, t, rng, names=NAMES[:-1])
        if k % 2:
            assert core.on_view("lidar", _values(rng, "lidar"), t - TICK, receive_ns=t, now_sim_ns=t) is None
            assert core.on_skip("lidar", t, now_sim_ns=t) is None
        waited.append("lidar" in core.waiting_for(t))
        core.tick(t)
        core.on_action(np.zeros(A), t)
    assert sum(waited) <= 2 * LATE_AFTER and not any(waited[-4:]), waited


def test_one_message_after_a_stall_keeps_the_sensor_waited_for(model):
    core = _core(model, window_s=0.015)
    rng = np.random.default_rng(22)
    _send_all(core, T0, rng, names=NAMES[:-1])
    core.tick(T0)                                       # lidar stalled past wait_s
    core.on_action(np.zeros(A), T0)
    t = T0 + TICK
    assert core.on_view("lidar", _values(rng, "lidar"), T0, receive_ns=t, now_sim_ns=t) is None
    assert "lidar" in core.waiting_for(t)               # waited for again at the next tick


# ---------------------------------------------------------------------------------------------- diagnostics
def test_diagnostics_counters_rate_age_latency_and_levels(model):
    clock = iter(range(0, 10**12, 7_000))               # fake perf counter: 7 us per call
    core = _core(model, stale_after_s=1.0, clock_ns=lambda: next(clock))
    rng = np.random.default_rng(10)
    wall = 0
    for k in range(50):                                 # 1 s of 50 Hz: lidar stops after tick 39
        t = T0 + k * TICK
        wall = k * TICK
        for n in NAMES:
            if n != "lidar" or k < 40:
                core.on_view(n, _values(rng, n), None if n == "contacts" else t, wall, t)
        core.tick(t)
    core.on_view("angles", np.zeros(5), T0, wall, T0 + 49 * TICK)   # a late message
    st = {s.name: s for s in core.diagnostics(wall)}
    assert [s.name for s in core.diagnostics(wall)] == NAMES
    ok = st["angles"]
    assert ok.values["received"] == "51" and ok.values["accepted"] == "50"
    assert ok.values["rejected_late"] == "1" and ok.level == "WARN"
    assert float(ok.values["rate_hz"]) == pytest.approx(50.0, rel=0.01)
    assert ok.values["age_s"] == "0.0000"
    assert float(ok.values["step_latency_p50_us"]) == pytest.approx(7.0)
    assert float(ok.values["step_latency_max_us"]) == pytest.approx(7.0)
    lidar = st["lidar"]
    assert lidar.level == "WARN" and lidar.values["present"] == "false"
    assert lidar.values["missing_ticks"] == "9"           # ticks 41..49 (tick 40 still has tick 39's message)
    assert lidar.values["age_s"] == f"{10 * TICK / NS:.4f}"
    assert st["hull_velocity"].level == "OK" and st["hull_velocity"].message == "present"
    # the next report: no new problems for the live views; lidar silent for over 1 s -> STALE
    wall += int(2.5 * NS)
    st = {s.name: s for s in core.diagnostics(wall)}
    assert st["lidar"].level == "STALE" and "no message" in st["lidar"].message
    # live views silent too now (no ticks, no messages for 2.5 s): STALE as well, rate decayed to 0
    assert st["angles"].level == "STALE"
    assert float(st["angles"].values["rate_hz"]) == pytest.approx(0.0)


def test_diagnostics_before_anything(model):
    core = _core(model)
    st = core.diagnostics(0)
    assert [s.level for s in st] == ["STALE"] * len(NAMES)
    assert st[0].values["step_latency_p50_us"] == "none" and st[0].values["age_s"] == "none"


def test_ok_after_recovery(model):
    core = _core(model)
    rng = np.random.default_rng(12)
    for k in range(3):
        _send_all(core, T0 + k * TICK, rng, names=NAMES[:-1])
        core.tick(T0 + k * TICK)
    assert {s.name: s.level for s in core.diagnostics(3 * TICK)}["lidar"] == "STALE"
    for k in range(3, 6):
        _send_all(core, T0 + k * TICK, rng)
        core.tick(T0 + k * TICK)
    levels = {s.name: s.level for s in core.diagnostics(6 * TICK)}
    assert levels == dict.fromkeys(NAMES, "OK")


def test_real_latency_is_small(model):
    core = _core(model)
    rng = np.random.default_rng(13)
    for k in range(200):
        _send_all(core, T0 + k * TICK, rng)
        core.tick(T0 + k * TICK)
    p50, pmax = core.latency_us()
    assert p50 is not None and 0 < p50 < 2000 and pmax >= p50


def test_numpy_adapter_encodes_unannounced_views_at_the_tick(model):
    """NumpyFilterAdapter.step_views: views announced with view_arrived are not encoded again, views that were
    not (or whose buffer object changed) are encoded at the tick; both give one NumpyBeliefFilter.step."""
    ref, adapter = NumpyBeliefFilter.from_model(model), NumpyFilterAdapter(NumpyBeliefFilter.from_model(model))
    rng = np.random.default_rng(4)
    for t in range(12):
        views = {v.name: rng.normal(size=v.size).astype(np.float32) for v in VIEWS}
        mask = rng.random(len(VIEWS)) > 0.3
        for i, v in enumerate(VIEWS):
            if t % 2 and i % 2:                       # some announced as they "arrive", the rest at the tick
                adapter.view_arrived(i, views[v.name])
        a = rng.normal(size=model.action_dim).astype(np.float32)
        vec, _ = ref.pack(views)
        expected = [x.copy() for x in ref.step(a, vec, mask)]
        got = adapter.step_views(a, views, mask)
        np.testing.assert_array_equal(got[0], expected[0])
        np.testing.assert_array_equal(got[1], expected[1])
        adapter.action_known(rng.normal(size=model.action_dim).astype(np.float32))   # a prior for another action


def test_an_action_that_comes_before_its_tick_waits_for_it(model):
    """A replay that runs ahead of the belief can deliver the answer to tick t before tick t is fused: it must
    not stand in for a_{t-1} at tick t, and becomes a_t once tick t is fused. Same beliefs as causal order."""
    rng = np.random.default_rng(9)
    actions = rng.uniform(-1, 1, (6, A)).astype(np.float32)
    causal, ahead = _core(model), _core(model)
    for k in range(6):
        t = T0 + k * TICK
        state = rng.bit_generator.state
        _send_all(causal, t, rng)
        rng.bit_generator.state = state
        _send_all(ahead, t, rng)
        if k >= 1:
            assert ahead.on_action(actions[k], t) is None          # early: the answer to the tick about to be fused
            np.testing.assert_array_equal(ahead.prev_action, actions[k - 1])
        m1, v1, _ = causal.tick(t)
        m2, v2, _ = ahead.tick(t)
        np.testing.assert_array_equal(m1, m2)
        np.testing.assert_array_equal(v1, v2)
        causal.on_action(actions[k], t)
        if k == 0:
            ahead.on_action(actions[k], t)
        np.testing.assert_array_equal(ahead.prev_action, actions[k])
        assert ahead.ready(t + TICK) == causal.ready(t + TICK)
    assert ahead.on_action(actions[0], T0) == "out_of_order"


def test_diagnostics_count_ticks_whose_belief_hit_the_clamp(model):
    """A tick fused from absurd view values (the mean clamped at +-MEAN_LIMIT) shows in every view's status as
    ``clamp_hits``; ordinary ticks do not."""
    core = _core(model)
    rng = np.random.default_rng(3)
    _send_all(core, T0, rng)
    core.tick(T0)
    assert {s.values["clamp_hits"] for s in core.diagnostics(1)} == {"0"}
    t = T0 + TICK
    for n in NAMES:
        core.on_view(n, np.full(SIZE[n], 1e9, np.float32) if n != "contacts" else np.ones(2, np.float32), t, t, t)
    core.tick(t)
    assert {s.values["clamp_hits"] for s in core.diagnostics(2)} == {"1"}

"""BipedalWalker multi-view wrappers (sim_bridges.bipedal.env): view split, check_env, missing-view masks,
mean imputation and the belief observation against MVSSM.step by hand."""
from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from f2c_core.checkpoint import save_checkpoint
from f2c_core.cmc import CMC
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.views import ViewSpecError, load_views
from sim_bridges.bipedal.env import (
    DEFAULT_SCENARIO,
    BeliefObservation,
    MeanImputationFlatten,
    MissingViews,
    MultiViewObservation,
    load_fill,
    load_scenario,
    make_bipedal_env,
    view_means,
)

torch.set_num_threads(1)

# the paper's 5 views of the 24-float BipedalWalker-v3 observation, split as the reference implementation does
# (0 hull angle, 1 hull angular velocity, 2-3 hull velocity x/y, 4-7 hip1/knee1 angle and speed, 8 leg1 contact,
#  9-12 hip2/knee2 angle and speed, 13 leg2 contact, 14-23 lidar)
PAPER_VIEWS = [
    ("angles", "real", [0, 4, 6, 9, 11]),
    ("angular_speeds", "real", [1, 5, 7, 10, 12]),
    ("hull_velocity", "real", [2, 3]),
    ("contacts", "binary", [8, 13]),
    ("lidar", "real", list(range(14, 24))),
]
NAMES = [n for n, _, _ in PAPER_VIEWS]


def _views():
    return load_scenario().views


def _fill():
    rng = np.random.default_rng(7)
    # inside every view's observation space (contacts in [0, 1]), like real train means
    return {v.name: rng.uniform(0.05 if v.kind == "binary" else -0.5, 0.95 if v.kind == "binary" else 0.5,
                                v.size).astype(np.float32) for v in _views()}


def _check(env: gym.Env) -> None:
    # The render check would open pygame windows of the base env (nothing of ours); the close check still
    # recreates the whole stack from env.spec (every wrapper records its constructor arguments).
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=False)              # SB3's checker too (rewards must be Python floats)


def _random_mvssm(transition: str = "mlp", seed: int = 0) -> MVSSM:
    torch.manual_seed(seed)
    model = MVSSM(_views(), 4, ModelConfig(latent_dim=6, hidden_dim=16, transition=transition, gru_dim=12,
                                          lstm_dim=12))
    # non-trivial standardisation so that normalisation is exercised
    g = torch.Generator().manual_seed(seed + 1)
    mean = torch.randn(model.obs_mean.shape, generator=g) * 0.3
    std = torch.rand(model.obs_std.shape, generator=g) + 0.5
    model.set_normalization(mean, std)
    return model.eval()


@pytest.fixture(scope="module")
def f2c_ckpt(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("ckpt") / "f2c.pt"
    save_checkpoint(path, _random_mvssm(), "f2c", {})
    return path


@pytest.fixture(scope="module")
def cmc_ckpt(tmp_path_factory) -> Path:
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("ckpt") / "cmc.pt"
    save_checkpoint(path, CMC(_views(), 4, ModelConfig(latent_dim=6, hidden_dim=16)), "cmc", {})
    return path


# ---------------------------------------------------------------------------------------------- views
def test_config_matches_the_paper_views():
    views = load_views(DEFAULT_SCENARIO)
    assert [(v.name, v.kind, list(v.indices)) for v in views] == PAPER_VIEWS
    assert [v.size for v in views] == [5, 5, 2, 2, 10]
    scen = load_scenario()
    assert (scen.env_id, scen.action_dim, scen.max_episode_steps) == ("BipedalWalker-v3", 4, 1600)


def test_view_split_matches_raw_observation():
    raw = gym.make("BipedalWalker-v3")
    mv = MultiViewObservation(gym.make("BipedalWalker-v3"), DEFAULT_SCENARIO)
    assert list(mv.observation_space.spaces) == NAMES
    assert mv.observation_space["contacts"] == gym.spaces.Box(0.0, 1.0, (2,), np.float32)
    o_raw, _ = raw.reset(seed=5)
    o_mv, _ = mv.reset(seed=5)
    rng = np.random.default_rng(0)
    for t in range(80):
        assert list(o_mv) == NAMES
        for name, _, idx in PAPER_VIEWS:
            np.testing.assert_array_equal(o_mv[name], o_raw[idx].astype(np.float32), err_msg=f"{name} at t={t}")
            assert o_mv[name].dtype == np.float32
        assert set(np.unique(o_mv["contacts"])) <= {0.0, 1.0}
        a = rng.uniform(-1, 1, 4).astype(np.float32)
        o_raw, _, term, trunc, _ = raw.step(a)
        o_mv, _, term2, trunc2, _ = mv.step(a)
        assert (term, trunc) == (term2, trunc2)
        if term or trunc:
            break


def test_bad_indices_fail_clearly():
    from f2c_core.views import ViewSpec

    with pytest.raises(ViewSpecError, match="indices"):
        MultiViewObservation(gym.make("BipedalWalker-v3"), [ViewSpec("x", indices=(3, 24))])


# ---------------------------------------------------------------------------------------------- check_env
@pytest.mark.parametrize("rep, pattern", [
    ("raw", "none"), ("raw", "random_k:2"), ("raw", "fixed:lidar"), ("vanilla", "random_k:3"),
    ("f2c", "none"), ("f2c", "random_k:2"), ("f2c_var", "rate:0.4"), ("cmc", "random_k:4"),
])
def test_check_env(rep, pattern, f2c_ckpt, cmc_ckpt):
    kwargs = {"fill": _fill(), "max_episode_steps": 200}
    if rep in ("raw", "vanilla"):
        env = make_bipedal_env(pattern=pattern, representation=rep, seed=1, **kwargs)
    elif rep == "cmc":
        env = make_bipedal_env(pattern=pattern, representation=cmc_ckpt, seed=1, **kwargs)
    else:
        env = make_bipedal_env(pattern=pattern, representation=f2c_ckpt, seed=1, use_variance=rep == "f2c_var",
                               **kwargs)
    _check(env)
    expected = {"raw": None, "vanilla": (24,), "f2c": (6,), "f2c_var": (12,), "cmc": (6,)}[rep]
    if expected is not None:
        assert env.observation_space.shape == expected


def test_sb3_multi_input_policy_accepts_views():
    from stable_baselines3 import PPO

    env = make_bipedal_env(pattern="random_k:2", seed=0)
    model = PPO("MultiInputPolicy", env, n_steps=64, batch_size=32, device="cpu")
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4,)


def test_check_env_plain_stack():
    env = MultiViewObservation(gym.make("BipedalWalker-v3"), DEFAULT_SCENARIO)
    _check(env)
    _check(MeanImputationFlatten(MissingViews(env, "random_k:1", seed=0)))


# ---------------------------------------------------------------------------------------------- masks
def _rollout_masks(env: gym.Env, seed: int, steps: int = 60) -> tuple[np.ndarray, list[dict]]:
    obs, info = env.reset(seed=seed)
    masks, obs_l = [info["view_mask"]], [obs]
    assert np.array_equal(env.get_wrapper_attr("current_mask"), info["view_mask"])
    env.action_space.seed(seed)
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(env.action_space.sample())
        assert np.array_equal(env.get_wrapper_attr("current_mask"), info["view_mask"])
        masks.append(info["view_mask"])
        obs_l.append(obs)
        if term or trunc:
            break
    return np.stack(masks), obs_l


def test_random_k_drops_exactly_k_and_fills():
    fill = _fill()
    env = make_bipedal_env(pattern="random_k:2", seed=3, fill=fill)
    masks, obs = _rollout_masks(env, seed=11)
    assert masks.dtype == bool and masks.shape[1] == 5
    assert (masks.sum(1) == 3).all()
    assert len({tuple(m) for m in masks}) > 3          # the dropped views change from step to step
    for m, o in zip(masks, obs):
        for i, name in enumerate(NAMES):
            if not m[i]:
                np.testing.assert_array_equal(o[name], fill[name])


def test_fixed_lidar_missing_all_episode():
    env = make_bipedal_env(pattern="fixed:lidar", seed=0, max_episode_steps=300)
    masks, obs = _rollout_masks(env, seed=2, steps=300)
    assert (~masks[:, NAMES.index("lidar")]).all()
    assert masks[:, [i for i, n in enumerate(NAMES) if n != "lidar"]].all()
    assert all(np.array_equal(o["lidar"], np.zeros(10, np.float32)) for o in obs)  # default fill: zeros


def test_masks_reproducible_with_seed():
    a, _ = _rollout_masks(make_bipedal_env(pattern="random_k:2", seed=4), seed=21)
    b, _ = _rollout_masks(make_bipedal_env(pattern="random_k:2", seed=9), seed=21)
    c, _ = _rollout_masks(make_bipedal_env(pattern="random_k:2", seed=4), seed=22)
    n = min(len(a), len(b), len(c))
    np.testing.assert_array_equal(a[:n], b[:n])        # reset(seed=...) decides the masks
    assert not np.array_equal(a[:n], c[:n])
    # constructor seed alone (unseeded resets): same seed -> same masks, episode after episode
    e1 = MissingViews(MultiViewObservation(gym.make("BipedalWalker-v3"), DEFAULT_SCENARIO), "random_k:2", seed=5)
    e2 = MissingViews(MultiViewObservation(gym.make("BipedalWalker-v3"), DEFAULT_SCENARIO), "random_k:2", seed=5)
    for _ in range(2):
        e1.reset()
        e2.reset()
        np.testing.assert_array_equal(e1.episode_masks, e2.episode_masks)
    assert e1.episode_masks.shape == (1600, 5)         # one mask per episode, the env's max_episode_steps


def test_missing_views_needs_dict_observation():
    with pytest.raises(TypeError, match="MultiViewObservation"):
        MissingViews(gym.make("BipedalWalker-v3"), "random_k:1")


# ---------------------------------------------------------------------------------------------- vanilla
def test_mean_imputation_flatten():
    fill = _fill()
    raw = gym.make("BipedalWalker-v3")
    env = make_bipedal_env(pattern="random_k:2", seed=0, fill=fill, representation="vanilla")
    offsets = np.cumsum([0] + [len(idx) for _, _, idx in PAPER_VIEWS])
    o_raw, _ = raw.reset(seed=8)
    o, info = env.reset(seed=8)
    rng = np.random.default_rng(1)
    for _ in range(50):
        assert o.shape == (24,) and o.dtype == np.float32
        for i, (name, _, idx) in enumerate(PAPER_VIEWS):
            part = o[offsets[i]:offsets[i + 1]]
            expected = o_raw[idx] if info["view_mask"][i] else fill[name]
            np.testing.assert_array_equal(part, expected.astype(np.float32))
        a = rng.uniform(-1, 1, 4)
        o_raw, *_ = raw.step(a)
        o, _, term, trunc, info = env.step(a)
        if term or trunc:
            break


def test_mean_imputation_source_order_is_raw_observation():
    raw = gym.make("BipedalWalker-v3")
    views = MultiViewObservation(gym.make("BipedalWalker-v3"), DEFAULT_SCENARIO)
    env = MeanImputationFlatten(MissingViews(views, "none"), source_order=True)
    np.testing.assert_array_equal(env.observation_space.low, raw.observation_space.low[:8].tolist()
                                  + [0.0] + raw.observation_space.low[9:13].tolist() + [0.0]
                                  + raw.observation_space.low[14:].tolist())
    o_raw, _ = raw.reset(seed=3)
    o, _ = env.reset(seed=3)
    np.testing.assert_array_equal(o, o_raw)


def test_view_means_and_load_fill(tmp_path):
    from f2c_core.dataset import Trajectories

    views = _views()
    T = 12
    rng = np.random.default_rng(0)
    obs = {v.name: rng.normal(size=(T, v.size)).astype(np.float32) for v in views}
    masks = np.ones((T, 5), bool)
    masks[:6, 4] = False
    starts = np.zeros(T, bool)
    starts[[0, 6]] = True
    traj = Trajectories(views, obs, np.zeros((T, 4), np.float32), np.zeros(T, np.float32), starts,
                        np.zeros(T, bool), masks)
    means = view_means(traj)
    np.testing.assert_allclose(means["lidar"], obs["lidar"][6:].mean(0), rtol=1e-6)   # observed steps only
    np.testing.assert_allclose(view_means(traj, [0])["angles"], obs["angles"][:6].mean(0), rtol=1e-6)
    traj.save(tmp_path / "train.npz")
    loaded = load_fill(tmp_path / "train.npz", views)
    np.testing.assert_allclose(loaded["angles"], means["angles"], rtol=1e-6)
    with pytest.raises(ValueError, match="unknown view"):
        load_fill({"nope": [0.0]}, views)
    with pytest.raises(ValueError, match="shape"):
        load_fill({"angles": [0.0]}, views)
    with pytest.raises(ValueError, match="outside"):
        make_bipedal_env(fill={"contacts": [-1.0, 0.5]})


# ---------------------------------------------------------------------------------------------- belief
@pytest.mark.parametrize("transition, pattern", [("mlp", "random_k:2"), ("mlp", "fixed:lidar"),
                                                  ("gru", "random_k:3"), ("lstm", "random_k:3"),
                                                  ("none", "random_k:1")])
def test_belief_observation_equals_mvssm_step(tmp_path, transition, pattern):
    model = _random_mvssm(transition, seed=3)
    path = tmp_path / "m.pt"
    save_checkpoint(path, model, "f2c", {})
    env = make_bipedal_env(pattern=pattern, seed=0, representation=path, use_variance=True, max_episode_steps=120)
    # the same stack without the belief wrapper shows what the belief wrapper received
    ref = make_bipedal_env(pattern=pattern, seed=0, max_episode_steps=120)
    z, info = env.reset(seed=13)
    o, info_ref = ref.reset(seed=13)
    rng = np.random.default_rng(2)
    belief = None
    prev_action = torch.zeros(1, 4)
    D = model.cfg.latent_dim
    steps = 0
    with torch.no_grad():
        while True:
            np.testing.assert_array_equal(info["view_mask"], info_ref["view_mask"])
            vec, _ = model.pack_views(o, (1,))
            mask = torch.from_numpy(info_ref["view_mask"]).unsqueeze(0).float()
            belief = model.step(belief, prev_action, vec, (), mask)
            np.testing.assert_allclose(z[:D], belief.mean[0].numpy(), atol=1e-4, err_msg=f"mean at step {steps}")
            np.testing.assert_allclose(z[D:], belief.logvar[0].numpy(), atol=1e-4, err_msg=f"logvar at {steps}")
            a = rng.uniform(-1, 1, 4).astype(np.float32)
            z, _, term, trunc, info = env.step(a)
            o, _, term_r, trunc_r, info_ref = ref.step(a)
            assert (term, trunc) == (term_r, trunc_r)
            prev_action = torch.from_numpy(a).unsqueeze(0)
            steps += 1
            if term or trunc:
                break
    assert steps >= 20
    # a second episode restarts the filter (first step uses the N(0, I) prior, no previous belief)
    z2, _ = env.reset(seed=13)
    o2, info2 = ref.reset(seed=13)
    vec, _ = model.pack_views(o2, (1,))
    with torch.no_grad():
        b0 = model.step(None, torch.zeros(1, 4), vec, (), torch.from_numpy(info2["view_mask"]).unsqueeze(0).float())
    np.testing.assert_allclose(z2[:D], b0.mean[0].numpy(), atol=1e-4)


def test_belief_without_missing_views_wrapper_uses_all_views(f2c_ckpt):
    env = BeliefObservation(MultiViewObservation(gym.make("BipedalWalker-v3"), DEFAULT_SCENARIO), f2c_ckpt)
    model = env.model
    o_env = MultiViewObservation(gym.make("BipedalWalker-v3"), DEFAULT_SCENARIO)
    z, _ = env.reset(seed=1)
    o, _ = o_env.reset(seed=1)
    with torch.no_grad():
        b = model.step(None, torch.zeros(1, 4), model.pack_views(o, (1,))[0])
    np.testing.assert_allclose(z, b.mean[0].numpy(), atol=1e-4)
    assert env.observation_space.shape == (6,)


def test_belief_rejects_mismatched_views(tmp_path):
    from f2c_core.views import ViewSpec

    other = [ViewSpec("angles", size=5), ViewSpec("lidar", size=10)]
    path = tmp_path / "other.pt"
    save_checkpoint(path, MVSSM(other, 4, ModelConfig(latent_dim=4, hidden_dim=8)), "f2c", {})
    with pytest.raises(ViewSpecError, match="angular_speeds"):
        make_bipedal_env(representation=path)


def test_cmc_observation_matches_represent(cmc_ckpt):
    from f2c_core.checkpoint import load_model

    model, _ = load_model(cmc_ckpt)
    env = make_bipedal_env(pattern="random_k:2", seed=0, representation=cmc_ckpt)
    ref = make_bipedal_env(pattern="random_k:2", seed=0)
    z, _ = env.reset(seed=4)
    o, info = ref.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(10):
        vec = torch.zeros(1, 5, 10)
        for i, v in enumerate(model.views):
            vec[0, i, : v.size] = torch.from_numpy(o[v.name])
        with torch.no_grad():
            r = model.represent(vec, (), torch.from_numpy(info["view_mask"]).unsqueeze(0))
        np.testing.assert_allclose(z, r[0].numpy(), atol=1e-5)
        a = rng.uniform(-1, 1, 4)
        z, *_ = env.step(a)
        o, _, _, _, info = ref.step(a)


def test_factory_rejects_unknown_representation():
    with pytest.raises(FileNotFoundError, match="raw"):
        make_bipedal_env(representation="no_such_checkpoint.pt")


def test_belief_observation_counts_clamped_steps_per_episode(tmp_path) -> None:
    """``episode_clamp_hits``: steps of the current episode whose belief mean reached +-MEAN_LIMIT. A model whose
    standardisation blows every view up (std 1e-9) clamps at every step; the ordinary one never; reset restarts
    the count (the evaluation reports the fraction of episodes with any, experiments.bipedal.evaluate)."""
    counts = {}
    for name, std in (("ordinary", None), ("wild", 1e-9)):
        model = _random_mvssm()
        if std is not None:
            model.set_normalization(model.obs_mean, torch.full_like(model.obs_std, std))
        path = tmp_path / f"{name}.pt"
        save_checkpoint(path, model, "f2c", {})
        env = make_bipedal_env(DEFAULT_SCENARIO, "none", seed=0, representation=str(path), max_episode_steps=20)
        env.reset(seed=1)
        for _ in range(12):
            env.step(env.action_space.sample() * 0)
        belief = env
        while not isinstance(belief, BeliefObservation):
            belief = belief.env
        counts[name] = belief.episode_clamp_hits
        env.reset(seed=2)
        assert belief.episode_clamp_hits == (1 if std is not None else 0)   # the reset step itself
    assert counts == {"ordinary": 0, "wild": 13}                            # reset + 12 steps


def test_clamp_fraction_and_its_table() -> None:
    from experiments.bipedal.evaluate import aggregate_returns, clamp_fraction, clamp_markdown

    seeds = [{"method": "slac", "train_k": 2, "seed": s, "by_k": {"2": {"mean": 1.0, "clamp_steps": c}}}
             for s, c in ((0, [0, 3, 0, 0]), (1, [1, 0]))]
    vanilla = [{"method": "vanilla", "train_k": 2, "seed": 0, "by_k": {"2": {"mean": 2.0, "clamp_steps": None}}}]
    assert clamp_fraction([r["by_k"]["2"] for r in seeds]) == pytest.approx(2 / 6)
    assert clamp_fraction([r["by_k"]["2"] for r in vanilla]) is None
    rows = aggregate_returns(seeds + vanilla, [2])
    assert {r["method"]: r["clamped_fraction"] for r in rows} == {"slac": pytest.approx(1 / 3), "vanilla": None}
    table = clamp_markdown(rows, [2])
    assert "| SLAC | 2 | 33 % |" in table and "Vanilla" not in table


def test_f2c_against_the_best_baseline_with_a_bootstrap_interval() -> None:
    """Hand case: at k = 2 F2C's seeds (10, 12, 14) against SLAC's (1, 2, 3) and Vanilla's (5, 5, 5): the best
    baseline is Vanilla, the difference 7, and every bootstrap resample lies in [10 - 5, 14 - 5] = [5, 9], so the
    interval is inside it and above 0. At k = 3 only a random-k F2C exists and no baseline: left out."""
    from experiments.bipedal.evaluate import difference_markdown, f2c_vs_best_baseline

    def row(method, train_k, k, per_seed):
        return {"method": method, "train_k": train_k, "eval_k": k, "mean_return": float(np.mean(per_seed)),
                "per_seed": per_seed}

    rows = [row("f2c", "2", 2, [10, 12, 14]), row("slac", "2", 2, [1, 2, 3]), row("vanilla", "2", 2, [5, 5, 5]),
            row("f2c", "random", 2, [100, 100]), row("f2c", "random", 3, [1.0])]
    diffs = f2c_vs_best_baseline(rows, [2, 3], n_boot=2000)
    assert len(diffs) == 1
    d = diffs[0]
    assert d["best_baseline"] == "vanilla" and d["difference"] == pytest.approx(7.0) and d["train_k"] == "2"
    assert 5.0 <= d["ci95"][0] < 7.0 < d["ci95"][1] <= 9.0 and d["above_zero"]
    assert "| 2 | 2 | Vanilla-RL | +7.0 |" in difference_markdown(diffs)
    close = f2c_vs_best_baseline([row("f2c", "4", 4, [0, 10]), row("slac", "4", 4, [4, 6])], [4], n_boot=2000)
    assert close[0]["ci95"][0] < 0 < close[0]["ci95"][1] and not close[0]["above_zero"]

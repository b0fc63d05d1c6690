"""Representation-quality measures (f2c_core.representation), the reconstruction errors they sit next to
(f2c_core.evaluate) checked by hand, and their wiring into `f2c evaluate` and pipeline stage 4."""
import json

import numpy as np
import pytest
import torch

from f2c_core.cli import build_parser, main
from f2c_core.dataset import Trajectories
from f2c_core.evaluate import fixed_subset_table, missing_view_errors, view_errors
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.representation import (
    active_dimensions,
    activity_ratio,
    fit_linear_probe,
    probe_scores,
    representation_quality,
)
from f2c_core.views import ViewSpec


# ---------------------------------------------------------------------------------------------- active dimensions
@pytest.mark.parametrize("m", [0, 1, 3, 7])
def test_exactly_m_informative_dimensions_are_active(m):
    rng = np.random.default_rng(m)
    N, D = 400, 8
    informative = rng.permutation(D)[:m]
    t = np.arange(N)
    mean = 0.01 * rng.normal(size=(N, D))                  # barely moves ...
    var = np.ones((N, D))                                   # ... next to a prior-like posterior std 1
    for j, d in enumerate(informative):
        mean[:, d] = 2.0 * np.sin(0.05 * (j + 1) * t)       # varies over time by ~1.4 std ...
        var[:, d] = rng.uniform(0.005, 0.015, N)            # ... against a posterior std ~0.1
    count, ratio = active_dimensions(mean, var)
    assert count == m
    assert set(np.flatnonzero(ratio > 0.5)) == set(informative)
    d = informative[0] if m else 0                          # the ratio is the one defined, for any dimension
    np.testing.assert_allclose(ratio[d], mean[:, d].std() / np.sqrt(var[:, d].mean()))
    assert active_dimensions(mean, var, threshold=1e3)[0] == 0
    # [episodes, steps, D] pools every step of every episode
    np.testing.assert_allclose(activity_ratio(mean.reshape(4, 100, D), var.reshape(4, 100, D)), ratio)


# ---------------------------------------------------------------------------------------------- linear probe
def test_probe_recovers_a_linear_system_and_scores_unrelated_targets_near_zero():
    rng = np.random.default_rng(0)
    N, D, P = 3000, 6, 4
    x = rng.normal(size=(N, D))
    W = rng.normal(size=(D, P))
    b = np.array([100.0, -3.0, 0.5, 7.0])                   # a large offset: the bias must not be penalised
    y = x @ W + b + 0.01 * rng.normal(size=(N, P))
    probe = fit_linear_probe(x[:2000], y[:2000])
    np.testing.assert_allclose(probe.weight, W, atol=0.01)
    np.testing.assert_allclose(probe.bias, b, atol=0.01)
    s = probe_scores(probe, x[2000:], y[2000:])
    assert s["r2"] > 0.999 and s["n_targets"] == P
    assert s["mse"] == pytest.approx(1e-4, rel=0.2)         # the noise variance
    unrelated = rng.normal(size=(N, P))
    s = probe_scores(fit_linear_probe(x[:2000], unrelated[:2000]), x[2000:], unrelated[2000:])
    assert abs(s["r2"]) < 0.03
    assert s["mse"] == pytest.approx(1.0, abs=0.1)
    const = np.column_stack([y[:, 0], np.full(N, 5.0)])      # a constant target has no R^2
    s = probe_scores(fit_linear_probe(x[:2000], const[:2000]), x[2000:], const[2000:])
    assert s["n_targets"] == 1 and s["r2"] > 0.999


# ---------------------------------------------------------------------------------------------- errors by hand
VIEWS = [ViewSpec("contacts", "binary", size=2), ViewSpec("pos", "real", size=3)]


def tiny_model() -> MVSSM:
    torch.manual_seed(0)
    model = MVSSM(VIEWS, 1, ModelConfig(latent_dim=3, hidden_dim=8, critic_dim=4)).eval()
    mean = np.zeros((2, 3), np.float32)
    std = np.ones((2, 3), np.float32)
    mean[1], std[1] = [1.0, -2.0, 0.5], [2.0, 0.5, 3.0]     # internal order = spec order (vector views only)
    model.set_normalization(mean, std)
    return model


def raw_views(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (rng.random((n, 2)) > 0.5).astype(np.float32), rng.normal(0, 2, (n, 3)).astype(np.float32)


def hand_errors(model: MVSSM, s: torch.Tensor, contacts: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """Brier score of the contacts and MSE of pos in standardised units, from the decoders' raw outputs."""
    with torch.no_grad():
        out, _ = model.decode(s)
    prob = 1.0 / (1.0 + np.exp(-out[0, :, :2].double().numpy()))
    brier = ((prob - contacts) ** 2).mean(1)
    z = (pos - np.array([1.0, -2.0, 0.5])) / np.array([2.0, 0.5, 3.0])
    mse = ((out[1, :, :3].double().numpy() - z) ** 2).mean(1)
    return np.stack([brier, mse])


def test_view_errors_are_brier_and_standardised_mse_by_hand():
    model = tiny_model()
    contacts, pos = raw_views(7, 1)
    vec, _ = model.pack_views({"contacts": contacts, "pos": pos}, (7,))
    s = torch.randn(7, 3, generator=torch.Generator().manual_seed(2))
    got = view_errors(model, vec, [], s).double().numpy()
    np.testing.assert_allclose(got, hand_errors(model, s, contacts, pos), rtol=1e-5, atol=1e-6)


def tiny_trajectories(lengths: list[int], seed: int) -> Trajectories:
    contacts, pos = raw_views(sum(lengths), seed)
    starts = np.zeros(sum(lengths), bool)
    starts[np.cumsum([0] + lengths[:-1])] = True
    actions = np.random.default_rng(seed + 1).normal(size=(sum(lengths), 1)).astype(np.float32)
    return Trajectories(VIEWS, {"contacts": contacts, "pos": pos}, actions, np.zeros(sum(lengths), np.float32),
                        starts, np.roll(starts, -1))


def filter_by_hand(model: MVSSM, traj: Trajectories, a: int, b: int, mask: torch.Tensor
                   ) -> tuple[torch.Tensor, torch.Tensor]:
    """Belief of steps a..b-1 filtered from a with mask [T, V]: model.filter on one sequence -> mean, var [T, D]."""
    vec, _ = model.pack_views({v.name: traj.obs[v.name][a:b] for v in VIEWS}, (b - a,))
    pa = np.zeros((b - a, 1), np.float32)
    pa[1:] = traj.actions[a:b - 1]                          # prev_action[t] = a_{t-1}
    with torch.no_grad():
        out = model.filter(vec.unsqueeze(1), [], torch.from_numpy(pa).unsqueeze(1), mask.unsqueeze(1), sample=False)
    return out.post_mu[:, 0], out.post_logvar[:, 0].exp()


def test_missing_view_errors_average_the_missing_steps_by_hand():
    model = tiny_model()
    traj = tiny_trajectories([5, 4], 3)
    rows = {tuple(r["missing"]): r for r in fixed_subset_table(model, traj)}
    # and a per-step pattern: contacts hidden at the even steps, pos at steps 1 and 2
    pattern = torch.ones(5, 2, dtype=torch.bool)
    pattern[::2, 0] = False
    pattern[1:3, 1] = False
    err, cnt = missing_view_errors(model, traj, lambda T, e: pattern[:T].unsqueeze(1).numpy(), 1)
    hand_fixed, hand_sum, hand_cnt = {0: [], 1: []}, np.zeros(2), np.zeros(2)
    for a, b in traj.episodes():
        for idx in (0, 1):                                  # the view hidden over the whole episode
            mask = torch.ones(b - a, 2)
            mask[:, idx] = 0
            mu, _ = filter_by_hand(model, traj, a, b, mask)
            hand_fixed[idx].append(hand_errors(model, mu, traj.obs["contacts"][a:b], traj.obs["pos"][a:b])[idx])
        mask = pattern[: b - a]
        mu, _ = filter_by_hand(model, traj, a, b, mask.float())
        e = hand_errors(model, mu, traj.obs["contacts"][a:b], traj.obs["pos"][a:b])      # [V, T]
        hand_sum += (e * (~mask).T.numpy()).sum(1)
        hand_cnt += (~mask).sum(0).numpy()
    for missing, idx in (("contacts", 0), ("pos", 1)):     # mean over every step where the view was missing
        assert rows[(missing,)]["per_view"][missing] == pytest.approx(np.concatenate(hand_fixed[idx]).mean(), rel=1e-5)
    np.testing.assert_array_equal(cnt[0], hand_cnt)
    np.testing.assert_allclose(err[0], hand_sum, rtol=1e-5)


def test_probe_is_fitted_on_all_views_beliefs_by_hand():
    model = tiny_model()
    traj = tiny_trajectories([6, 5, 7, 6], 5)
    full = representation_quality(model, traj, seed=3)
    only_k0 = representation_quality(model, traj, ks=[0], seed=3)
    assert full["ks"] == [0, 1] and only_k0["ks"] == [0]
    for key in ("r2", "mse"):                               # the k > 0 beliefs do not enter the fit
        assert full["probe"]["by_k"][0][key] == pytest.approx(only_k0["probe"]["by_k"][0][key], rel=1e-6)
    eps = traj.episodes()
    split = full["probe"]["fit_episodes"], full["probe"]["score_episodes"]
    assert sorted(split[0] + split[1]) == [0, 1, 2, 3] and len(split[0]) == 2
    beliefs = [filter_by_hand(model, traj, a, b, torch.ones(b - a, 2)) for a, b in eps]   # all views present
    xs = [np.concatenate([beliefs[e][0].numpy() for e in part]) for part in split]
    ys = [np.concatenate([np.concatenate([traj.obs["contacts"][slice(*eps[e])], traj.obs["pos"][slice(*eps[e])]], 1)
                          for e in part]) for part in split]
    mean, std = ys[0].mean(0), ys[0].std(0)
    probe = fit_linear_probe(xs[0], (ys[0] - mean) / std)
    expected = probe_scores(probe, xs[1], (ys[1] - mean) / std)
    got = full["probe"]["by_k"][0]
    assert got["r2"] == pytest.approx(expected["r2"], rel=1e-4)
    assert got["mse"] == pytest.approx(expected["mse"], rel=1e-4)
    count, ratio = active_dimensions(np.concatenate([m.numpy() for m, _ in beliefs]),
                                     np.concatenate([v.numpy() for _, v in beliefs]))
    assert full["active"]["count"] == count and full["active"]["threshold"] == 0.5
    np.testing.assert_allclose(full["active"]["ratio"], ratio, rtol=1e-5)


# ---------------------------------------------------------------------------------------------- f2c evaluate
@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    d = tmp_path_factory.mktemp("repr")
    assert main(["synth", "--out", str(d / "train.npz"), "--episodes", "12", "--min-len", "20", "--max-len", "30"]) == 0
    assert main(["synth", "--out", str(d / "test.npz"), "--episodes", "4", "--seed", "1"]) == 0
    for method in ("f2c", "cmc"):
        assert main(["train", "--data", str(d / "train.npz"), "--out", str(d / method), "--preset", method,
                     "--preset", "smoke", "--no-progress", "--set", "model.hidden_dim=16"]) == 0
    return d


def test_f2c_evaluate_writes_representation_quality(trained, tmp_path, capsys):
    ckpts = [str(trained / m / "best.pt") for m in ("f2c", "cmc")]
    main(["evaluate", "--checkpoint", *ckpts, "--data", str(trained / "test.npz"), "--out", str(tmp_path / "ev"),
          "--max-steps", "30", "--active-threshold", "0.01"])
    text = capsys.readouterr().out
    assert "Representation quality" in text and "active dims" in text and "R2 k=3" in text
    res = json.loads((tmp_path / "ev" / "representation.json").read_text())
    assert set(res) == {"f2c (f2c)", "cmc (cmc)"}
    f2c, cmc = res["f2c (f2c)"], res["cmc (cmc)"]
    D = f2c["latent_dim"]
    assert f2c["active"]["threshold"] == 0.01 and len(f2c["active"]["ratio"]) == D
    assert f2c["active"]["count"] == sum(r > 0.01 for r in f2c["active"]["ratio"])
    assert cmc["active"] is None                             # CMC has no posterior variance
    for q in (f2c, cmc):
        assert q["n_steps"] == 4 * 30 and q["ks"] == [0, 1, 2, 3]
        probe = q["probe"]
        assert sorted(probe["fit_episodes"] + probe["score_episodes"]) == [0, 1, 2, 3]
        assert [r["k"] for r in probe["by_k"]] == [0, 1, 2, 3]
        assert all(np.isfinite(r["r2"]) and r["mse"] > 0 and r["n_targets"] == 14 for r in probe["by_k"])
        assert probe["by_k"][0]["r2"] > probe["by_k"][3]["r2"]   # fewer views, worse read-out (even smoke-trained)
    # CMC alone: no reconstruction tables, the representation still
    main(["evaluate", "--checkpoint", ckpts[1], "--data", str(trained / "test.npz"), "--out", str(tmp_path / "c")])
    assert (tmp_path / "c" / "representation.json").exists()
    assert not (tmp_path / "c" / "missing_view_eval.json").exists()
    main(["evaluate", "--checkpoint", ckpts[0], "--data", str(trained / "test.npz"), "--out", str(tmp_path / "n"),
          "--no-representation"])
    assert not (tmp_path / "n" / "representation.json").exists()
    assert (tmp_path / "n" / "missing_view_eval.json").exists()


def test_f2c_evaluate_help_explains_the_measures():
    _, sub = build_parser()
    text = sub.choices["evaluate"].format_help()
    assert "--active-threshold" in text and "--no-representation" in text
    assert "linear probe" in text and "posterior std" in text and "representation.json" in text


# ---------------------------------------------------------------------------------------------- pipeline stage 4
def test_pipeline_representation_table(trained, tmp_path):
    import shutil

    from experiments.bipedal.evaluate import EvalConfig, run_evaluation

    run = tmp_path / "run"
    (run / "data").mkdir(parents=True)
    shutil.copy(trained / "train.npz", run / "data" / "trajectories.npz")
    for method in ("f2c", "cmc"):
        shutil.copytree(trained / method, run / "pretrain" / f"{method}_s0")
    cfg = EvalConfig(repr_methods=["f2c", "cmc"], progress=False)
    lines: list[str] = []
    files = run_evaluation(run, cfg, returns=False, reconstruction=False, log=lines.append)["files"]
    assert set(files) == {"representation_json", "representation_md", "representation_png"}
    res = json.loads((run / "results" / "representation.json").read_text())
    assert [(r["method"], r["seed"]) for r in res["rows"]] == [("f2c", 0), ("cmc", 0)]
    f2c, cmc = res["rows"]
    assert 0 <= f2c["active"] <= f2c["latent_dim"] and cmc["active"] is None
    assert all(np.isfinite(f2c[f"r2_k{k}"]) and np.isfinite(cmc[f"r2_k{k}"]) for k in range(4))
    assert all(f2c[f"recon_k{k}"] > 0 for k in (1, 2, 3)) and cmc["recon_k1"] is None
    assert "validation split" in res["data"]
    md = (run / "results" / "representation.md").read_text()
    assert "| F2C | 0 |" in md and "| CMC | 0 | - |" in md and "R² k=3" in md
    assert (run / "results" / "representation.png").stat().st_size > 1000
    lines.clear()
    run_evaluation(run, cfg, returns=False, reconstruction=False, log=lines.append)
    assert sum("up to date, skipping" in s for s in lines) == 2, lines

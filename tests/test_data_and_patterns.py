"""View specs, missing-view patterns, the windowed dataset and checkpoints."""
import numpy as np
import pytest
import torch

from f2c_core.checkpoint import load_model, save_checkpoint
from f2c_core.dataset import SequenceDataset, Trajectories, split_episodes
from f2c_core.missing import Bursts, FixedK, FixedSubset, MissingRate, RandomK, parse_pattern
from f2c_core.mvssm import MVSSM, ModelConfig
from f2c_core.synthetic import make_synthetic
from f2c_core.views import ViewSpec, ViewSpecError, check_compatible, load_views, parse_views


def test_view_specs_parse_and_validate(tmp_path):
    f = tmp_path / "v.yaml"
    f.write_text("views:\n  - {name: a, size: 3}\n  - {name: c, size: 2, kind: binary}\n"
                 "  - {name: cam, kind: image, shape: [3, 8, 8]}\n  - {name: l, indices: [4, 5]}\n")
    views = load_views(f)
    assert [v.size for v in views] == [3, 2, 192, 2]
    assert views[0].normalize and not views[1].normalize and views[3].indices == (4, 5)
    assert parse_views([v.to_dict() for v in views]) == views
    with pytest.raises(ViewSpecError, match="duplicate"):
        parse_views([{"name": "a", "size": 1}, {"name": "a", "size": 2}])
    with pytest.raises(ViewSpecError, match="kind"):
        ViewSpec("x", "depth", size=2)
    with pytest.raises(ViewSpecError, match="unknown field"):
        ViewSpec.from_dict({"name": "x", "size": 2, "colour": 1})


def test_view_mismatch_names_every_difference():
    a = [ViewSpec("angles", size=5), ViewSpec("lidar", size=10)]
    b = [ViewSpec("angles", size=4), ViewSpec("sonar", size=10)]
    with pytest.raises(ViewSpecError) as e:
        check_compatible(a, b)
    msg = str(e.value)
    assert "'angles'" in msg and "[5]" in msg and "[4]" in msg and "'lidar'" in msg and "'sonar'" in msg


@pytest.mark.parametrize("k", [0, 1, 3, 5])
def test_random_k_drops_exactly_k_per_step_and_is_seeded(k):
    m = RandomK(k).sample(500, 5, np.random.default_rng(0))
    assert (m.sum(1) == 5 - k).all()
    assert np.array_equal(m, RandomK(k).sample(500, 5, np.random.default_rng(0)))
    if 0 < k < 5:
        assert np.allclose(m.mean(0), (5 - k) / 5, atol=0.07)  # uniform over views


def test_fixed_patterns_hold_for_the_whole_episode():
    m = FixedSubset((1, 3)).sample(50, 5, np.random.default_rng(0))
    assert not m[:, [1, 3]].any() and m[:, [0, 2, 4]].all()
    m = FixedK(2).sample(50, 5, np.random.default_rng(1))
    assert (m == m[0]).all() and m[0].sum() == 3
    assert parse_pattern("fixed:lidar,0", ["angles", "x", "lidar"]).missing == (2, 0)


@pytest.mark.parametrize("eta", [0.0, 0.3, 0.5, 0.8])
def test_missing_rate_keeps_one_view_and_hits_the_rate(eta):
    m = MissingRate(eta).sample(200, 5, np.random.default_rng(2))
    assert (m.sum(1) >= 1).all()
    assert abs((~m).mean() - eta) < 1e-3
    with pytest.raises(ValueError):
        MissingRate(0.9).sample(10, 5, np.random.default_rng(0))


def test_bursts_are_stretches():
    m = Bursts(0.02, 15).sample(4000, 3, np.random.default_rng(3))
    gaps = []
    for v in range(3):
        run = 0
        for x in m[:, v]:
            if not x:
                run += 1
            elif run:
                gaps.append(run)
                run = 0
    assert len(gaps) > 10 and np.mean(gaps) > 5


def test_parse_pattern_errors_are_clear():
    for bad in ("random_k:x", "nope", "fixed:unknown"):
        with pytest.raises(ValueError, match="pattern"):
            parse_pattern(bad, ["a", "b"])
    assert parse_pattern("burst:0.1:4").spec == "burst:0.1:4"
    for bad in ("mix:", "mix:none|nope", "random_k_per_step:x"):
        with pytest.raises(ValueError, match="pattern"):
            parse_pattern(bad, ["a", "b"])


def test_episode_mixture_draws_one_condition_per_episode_in_equal_shares():
    pat = parse_pattern("mix:none|fixed:b|random_k:1|random_k:2", ["a", "b", "c", "d", "e"])
    assert pat.spec == "mix:none|fixed:1|random_k:1|random_k:2"
    rng = np.random.default_rng(0)
    kinds = []
    for _ in range(2000):
        m = pat.sample(50, 5, rng)
        missing = (~m).sum(1)
        assert len(set(missing)) == 1                      # one condition for the whole episode block
        if missing[0] == 1 and (~m[:, 1]).all():
            kinds.append("fixed:b")                       # the same view gone at every step
        else:
            kinds.append(int(missing[0]))
    counts = {k: kinds.count(k) for k in set(kinds)}
    # none 1/4; fixed:b 1/4 (+ random_k:1 choosing b 50 times in a row: never); random_k:1 1/4; random_k:2 1/4
    assert set(counts) == {0, "fixed:b", 1, 2}
    assert all(abs(c / 2000 - 0.25) < 0.04 for c in counts.values()), counts
    again = [pat.sample(50, 5, np.random.default_rng(7)) for _ in range(2)]
    assert np.array_equal(again[0], again[1])              # seeded


def test_random_k_per_step_spec_round_trips():
    assert parse_pattern("random_k_per_step").spec == "random_k_per_step"
    pat = parse_pattern("random_k_per_step:2")
    assert pat.spec == "random_k_per_step:2"
    missing = (~pat.sample(3000, 5, np.random.default_rng(0))).sum(1)
    assert set(np.unique(missing)) == {0, 1, 2}


def test_windows_never_cross_episodes_and_actions_are_a_t_minus_1():
    traj = make_synthetic(5, (10, 20), seed=0)
    ds = SequenceDataset(traj, 6)
    eps = traj.episodes()
    for s in ds.starts_arr:
        a, b = next(e for e in eps if e[0] <= s < e[1])
        assert s + 6 <= b
    batch = ds.batch(ds.starts_arr)
    for i, s in enumerate(ds.starts_arr):
        for t in range(6):
            idx = s + t
            expected = 0 if traj.episode_starts[idx] else traj.actions[idx - 1]
            assert np.allclose(batch["prev_action"][t, i].numpy(), expected)
    assert batch["vec"].shape == (6, len(ds), 4, 6)


def test_split_is_by_episode_and_seeded():
    traj = make_synthetic(10, (10, 12), seed=0)
    tr, va = split_episodes(traj, 0.2, seed=1)
    assert len(va) == 2 and not set(tr) & set(va) and sorted(tr + va) == list(range(10))
    assert split_episodes(traj, 0.2, seed=1) == (tr, va)


def test_trajectories_roundtrip(tmp_path):
    traj = make_synthetic(3, (5, 8), seed=0)
    traj.save(tmp_path / "d.npz")
    back = Trajectories.load(tmp_path / "d.npz")
    assert back.views == traj.views and np.array_equal(back.actions, traj.actions)
    assert np.array_equal(back.obs["contact"], traj.obs["contact"])


def test_checkpoint_loads_weights_only_and_rejects_mismatched_views(tmp_path, bipedal_views):
    torch.manual_seed(0)
    model = MVSSM(bipedal_views, 4, ModelConfig(latent_dim=6, hidden_dim=16))
    model.set_normalization(torch.rand(5, 10), torch.rand(5, 10) + 1)
    save_checkpoint(tmp_path / "m.pt", model, "f2c", {"seed": 0})
    raw = torch.load(tmp_path / "m.pt", weights_only=True)  # no code is unpickled
    assert raw["method"] == "f2c" and raw["views"][3]["kind"] == "binary"
    loaded, _ = load_model(tmp_path / "m.pt", bipedal_views)
    for (k, a), (_, b) in zip(model.state_dict().items(), loaded.state_dict().items()):
        assert torch.equal(a, b), k
    other = bipedal_views[:4] + [ViewSpec("lidar", "real", size=12)]
    with pytest.raises(ViewSpecError, match=r"'lidar'.*\[10\].*\[12\]"):
        load_model(tmp_path / "m.pt", other)
    with pytest.raises(ValueError, match="not an F2C checkpoint"):
        torch.save({"x": torch.zeros(1)}, tmp_path / "bad.pt")
        load_model(tmp_path / "bad.pt")

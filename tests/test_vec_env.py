"""MultiViewVecEnv (sim_bridges/bipedal/vec_env.py), the policy stage's fast path, against today's path:
SB3's DummyVecEnv over Monitor(make_bipedal_env(...)) stacks. Same seeds and actions -> the same observations
(beliefs), rewards, dones, masks, terminal observations and episode statistics."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from f2c_core.checkpoint import save_checkpoint
from sim_bridges.bipedal.env import make_bipedal_env
from sim_bridges.bipedal.vec_env import make_multiview_vec_env
from tests.test_bipedal_env import _fill, _random_mvssm

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "models" / "bipedal_f2c.pt"
N_ENVS = 3
STEPS = 150
LIMIT = 40           # short episodes: every env resets several times within the rollout
ATOL = 1e-5


@pytest.fixture(scope="module")
def ckpts(tmp_path_factory) -> dict[str, str]:
    from f2c_core.cmc import CMC
    from f2c_core.mvssm import ModelConfig
    from tests.test_bipedal_env import _views

    d = tmp_path_factory.mktemp("ckpts")
    save_checkpoint(d / "mlp.pt", _random_mvssm("mlp", 1), "f2c", {})
    save_checkpoint(d / "gru.pt", _random_mvssm("gru", 2), "f2c", {})
    save_checkpoint(d / "lstm.pt", _random_mvssm("lstm", 4), "f2c", {})
    torch.manual_seed(3)
    save_checkpoint(d / "cmc.pt", CMC(_views(), 4, ModelConfig(latent_dim=6, hidden_dim=16)), "cmc", {})
    return {"vanilla": "vanilla", "mlp": str(d / "mlp.pt"), "gru": str(d / "gru.pt"), "lstm": str(d / "lstm.pt"),
            "cmc": str(d / "cmc.pt"), "shipped": str(SHIPPED)}


def _rollout(venv, steps: int, seed: int) -> dict[str, list]:
    g = np.random.default_rng(seed)
    venv.seed(1234)
    out: dict[str, list] = {k: [] for k in ("obs", "rew", "done", "mask", "terminal", "episode", "truncated")}
    out["obs"].append(venv.reset())
    for _ in range(steps):
        act = g.uniform(-1.3, 1.3, (venv.num_envs, 4)).astype(np.float32)   # some beyond the action bounds
        obs, rew, done, infos = venv.step(act)
        out["obs"].append(obs)
        out["rew"].append(rew)
        out["done"].append(done)
        out["mask"].append(np.stack([i["view_mask"] for i in infos]))
        out["truncated"].append([i["TimeLimit.truncated"] for i in infos])
        t = len(out["rew"])
        out["terminal"] += [(t, k, i["terminal_observation"]) for k, i in enumerate(infos)
                            if "terminal_observation" in i]
        out["episode"] += [(k, i["episode"]["r"], i["episode"]["l"]) for k, i in enumerate(infos) if "episode" in i]
    venv.close()
    return out


@pytest.mark.parametrize("pattern", ["random_k:2", "fixed:lidar"])
@pytest.mark.parametrize("rep", ["vanilla", "mlp", "gru", "lstm", "cmc", "shipped"])
def test_same_rollout_as_dummy_vec_env(ckpts, rep: str, pattern: str) -> None:
    if rep == "shipped" and not SHIPPED.exists():
        pytest.skip("no shipped model")
    fill = _fill()
    seeds = [7000 + i for i in range(N_ENVS)]
    ref = DummyVecEnv([lambda s=s: Monitor(make_bipedal_env(pattern=pattern, seed=s, representation=ckpts[rep],
                                                            fill=fill, max_episode_steps=LIMIT)) for s in seeds])
    fast = make_multiview_vec_env(pattern=pattern, seeds=seeds, representation=ckpts[rep], fill=fill,
                                  max_episode_steps=LIMIT)
    assert fast.observation_space == ref.observation_space
    assert fast.action_space == ref.action_space
    a, b = _rollout(ref, STEPS, 5), _rollout(fast, STEPS, 5)
    exact = rep == "vanilla"
    for key in ("rew", "done", "mask", "truncated"):
        np.testing.assert_array_equal(np.asarray(b[key]), np.asarray(a[key]), err_msg=key)
    assert np.asarray(a["done"]).sum() >= 2 * N_ENVS                      # the rollout crossed resets
    assert not np.asarray(a["mask"]).all()                                 # views did go missing
    assert b["episode"] == a["episode"]
    assert [t[:2] for t in b["terminal"]] == [t[:2] for t in a["terminal"]]
    cmp = np.testing.assert_array_equal if exact else (
        lambda x, y, err_msg="": np.testing.assert_allclose(x, y, rtol=0, atol=ATOL, err_msg=err_msg))
    for t, (x, y) in enumerate(zip(b["obs"], a["obs"])):
        cmp(x, y, err_msg=f"obs at step {t}")
    for (t, k, x), (_, _, y) in zip(b["terminal"], a["terminal"]):
        cmp(x, y, err_msg=f"terminal obs at step {t}, env {k}")


def test_use_variance_and_monitor_flag(ckpts) -> None:
    seeds = [1, 2]
    ref = DummyVecEnv([lambda s=s: Monitor(make_bipedal_env(pattern="random_k:1", seed=s, representation=ckpts["mlp"],
                                                            use_variance=True, max_episode_steps=LIMIT))
                       for s in seeds])
    fast = make_multiview_vec_env(pattern="random_k:1", seeds=seeds, representation=ckpts["mlp"], use_variance=True,
                                  max_episode_steps=LIMIT)
    assert fast.env_is_wrapped(Monitor) == [True, True]
    a, b = _rollout(ref, 60, 9), _rollout(fast, 60, 9)
    for x, y in zip(b["obs"], a["obs"]):
        np.testing.assert_allclose(x, y, rtol=0, atol=ATOL)
    assert fast.timings["env"] > 0 and fast.timings["representation"] > 0


def test_bad_fill_and_representation_are_refused(ckpts, tmp_path) -> None:
    with pytest.raises(ValueError, match="outside its observation space"):
        make_multiview_vec_env(seeds=[0], fill={"contacts": np.array([3.0, 3.0], np.float32)})
    with pytest.raises(FileNotFoundError, match="representation"):
        make_multiview_vec_env(seeds=[0], representation=str(tmp_path / "missing.pt"))

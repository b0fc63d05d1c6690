"""The shipped SUMO models (models/sumo_f2c.pt + models/sumo_latent_ppo.zip): they load for config/sumo.yaml's four
junction views, and a seeded in-process evaluation episode (experiments.bipedal.evaluate's loop: the multi-view
SUMO env with the F2C belief, the PPO on the VecNormalize'd belief mean, deterministic) returns what
models/sumo_latent_ppo.json recorded for it: exactly on the recording machine's float platform, within a loose
tolerance elsewhere (a different last bit of a float32 matmul can change one phase choice, and the traffic after
it)."""
import json
from pathlib import Path

import numpy as np
import pytest

from experiments.bipedal.evaluate import eval_seed
from experiments.bipedal.shipped import float_platform

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
VIEWS = ROOT / "config" / "sumo.yaml"


def _info() -> dict:
    return json.loads((MODELS / "sumo_latent_ppo.json").read_text())


def test_the_shipped_sumo_files_load_for_the_scenario():
    from f2c_core.checkpoint import load_model
    from f2c_core.views import load_views
    from f2c_ros.latent_policy import LatentPolicy

    model, ckpt = load_model(MODELS / "sumo_f2c.pt", load_views(VIEWS))
    assert ckpt["method"] == "f2c" and model.cfg.latent_dim == 84 and model.cfg.transition == "lstm"
    assert [v.name for v in model.views] == ["junction_1", "junction_2", "junction_5", "junction_6"]
    policy = LatentPolicy.load(MODELS / "sumo_latent_ppo.zip")
    assert policy.vecnormalize is not None
    action = policy.act(np.zeros(84, np.float32), np.ones(84))
    assert action.shape == (4,) and np.isin(action, np.arange(4)).all()
    ev = _info()["evaluation"]
    assert set(ev["by_missing_views"]) == {"0", "1", "2"}
    assert all(len(r["returns"]) == ev["request"]["episodes"] for r in ev["by_missing_views"].values())


@pytest.mark.parametrize("k", [0, 1])
def test_the_shipped_sumo_pair_reproduces_its_recorded_episode(k):
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from sim_bridges.bipedal.env import make_bipedal_env

    ev = _info()["evaluation"]
    torch.set_num_threads(1)
    model = PPO.load(str(MODELS / "sumo_latent_ppo.zip"), device="cpu")
    seed = ev["request"]["seed"]
    env = make_bipedal_env(VIEWS, f"random_k:{k}", seed=seed, representation=MODELS / "sumo_f2c.pt")
    vn = VecNormalize.load(str(MODELS / "sumo_latent_ppo_vecnormalize.pkl"), DummyVecEnv([lambda: env]))
    vn.training, vn.norm_reward = False, False
    try:
        obs, _ = env.reset(seed=eval_seed(seed, k, 0))
        total, steps, done = 0.0, 0, False
        while not done:
            action, _ = model.predict(vn.normalize_obs(np.asarray(obs)[None]), deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action[0])
            total += float(reward)
            steps += 1
            done = bool(terminated or truncated)
    finally:
        env.close()
    want = ev["by_missing_views"][str(k)]["returns"][0]
    assert steps == 720
    if float_platform() == ev["float_platform"]:
        assert total == pytest.approx(want, abs=1e-6)
    else:
        assert total == pytest.approx(want, rel=0.25)

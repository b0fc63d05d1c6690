"""experiments/bipedal/diagnose_belief.py on a tiny trained MV-SSM: every measure is there and has its meaning."""
import json

import numpy as np

from experiments.bipedal.diagnose_belief import diagnose, main
from f2c_core.synthetic import make_synthetic
from f2c_core.train import load_config, train


def test_diagnosis_of_a_small_model(tmp_path):
    traj = make_synthetic(12, (30, 40), seed=0)
    data = tmp_path / "data.npz"
    traj.save(data)
    train(load_config(presets=["smoke"]), traj, tmp_path / "f2c", progress=False, tensorboard=False)
    r = diagnose(tmp_path / "f2c" / "best.pt", data, episodes=3, max_steps=25, jacobian_states=10)
    V = len(traj.views)
    assert sorted(r["by_k"]) == list(range(V + 1)) and r["method"] == "f2c" and r["episodes"] == 3
    for row in r["by_k"].values():
        assert np.isfinite(row["max_abs_mean"]) and row["median_abs_mean"] <= row["max_abs_mean"]
        assert row["clamped_steps"] == 0.0 and row["clamped_episodes"] == 0.0     # a small model stays bounded
    j = r["jacobian_spectral_radius"]
    assert j["states"] == 10 and 0 < j["median"] <= j["p90"] <= j["max"] and 0 <= j["fraction_above_1"] <= 1
    assert set(r["encoder_std"]) == {v.name for v in traj.views} and r["prior_std"] > 0
    assert main(["--checkpoint", str(tmp_path / "f2c" / "best.pt"), "--data", str(data), "--episodes", "2",
                 "--max-steps", "20", "--out", str(tmp_path / "out")]) == 0
    assert json.loads((tmp_path / "out" / "diagnosis.json").read_text())[0]["method"] == "f2c"
    assert "| f2c |" in (tmp_path / "out" / "diagnosis.md").read_text()

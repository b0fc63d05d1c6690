"""The shipped models: a seeded evaluation of the F2C MV-SSM + latent policy gives the returns written in
models/bipedal_latent_ppo.json (same seeds, deterministic actions; tolerance for float differences)."""
import json
from pathlib import Path

import pytest

from experiments.bipedal.shipped import MODELS, evaluate_shipped

TOLERANCE = 1.0  # return units; identical on this machine, small slack for other CPUs / BLAS


@pytest.mark.skipif(not (MODELS / "bipedal_latent_ppo.json").exists(), reason="no latent policy shipped yet")
def test_shipped_policy_return_matches_models_readme():
    info = json.loads((MODELS / "bipedal_latent_ppo.json").read_text())
    rec = info["evaluation"]["by_k"]["0"]
    got = evaluate_shipped(ks=[0], episodes=2)["0"]
    assert got["returns"] == pytest.approx(rec["returns"][:2], abs=TOLERANCE)


def test_shipped_files_are_loadable():
    from f2c_core.checkpoint import load_model
    from f2c_core.views import load_views
    model, ckpt = load_model(MODELS / "bipedal_f2c.pt", load_views(Path(MODELS).parent / "config" / "bipedal.yaml"))
    assert ckpt["method"] == "f2c" and model.cfg.latent_dim == 24
    assert (MODELS / "bipedal_expert_ppo.zip").exists()

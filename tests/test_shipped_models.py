"""The shipped models: a seeded evaluation of the F2C MV-SSM + latent policy under the demo's missing-view
conditions (experiments/bipedal/shipped.py CONDITIONS) gives the returns written in models/bipedal_latent_ppo.json
(same seeds, deterministic actions; tolerance for float differences), and those returns meet the demo's goals
(shipped.GOALS: every view >= 250, lidar missing >= 200, 1 / 2 views missing at random per step >= 150 / 100)."""
import json
from pathlib import Path

import pytest

from experiments.bipedal.shipped import CONDITIONS, GOALS, MODELS, evaluate_shipped

TOLERANCE = 1.0   # return units per episode; identical on this machine, slack for other CPUs / BLAS
EPISODES = 2      # of the recorded 10 per condition
GOAL_SLACK = 10.0  # the re-run's mean over EPISODES may fall this far below a goal (the 10-episode means may not)


def _recorded() -> dict:
    return json.loads((MODELS / "bipedal_latent_ppo.json").read_text())["evaluation"]


def test_recorded_evaluation_covers_the_demo_conditions():
    rec = _recorded()
    assert set(rec["by_condition"]) == set(CONDITIONS) == set(GOALS) and rec["episodes"] >= 10
    assert rec["goals"] == GOALS
    for name, r in rec["by_condition"].items():
        assert r["pattern"] == CONDITIONS[name] and len(r["returns"]) == rec["episodes"]


@pytest.mark.parametrize("condition", list(CONDITIONS))
def test_shipped_pair_reproduces_its_recorded_returns(condition):
    rec = _recorded()["by_condition"][condition]
    got = evaluate_shipped(conditions=[condition], episodes=EPISODES)[condition]
    assert got["returns"] == pytest.approx(rec["returns"][:EPISODES], abs=TOLERANCE)
    assert got["mean"] >= GOALS[condition] - GOAL_SLACK, (condition, got["returns"])


def test_recorded_evaluation_meets_the_demo_goals():
    rec = _recorded()
    for name, r in rec["by_condition"].items():
        assert r["mean"] >= GOALS[name], (name, r["mean"])


def test_shipped_files_are_loadable():
    from f2c_core.checkpoint import load_model
    from f2c_core.views import load_views
    model, ckpt = load_model(MODELS / "bipedal_f2c.pt", load_views(Path(MODELS).parent / "config" / "bipedal.yaml"))
    assert ckpt["method"] == "f2c" and model.cfg.latent_dim == 24
    assert (MODELS / "bipedal_expert_ppo.zip").exists()

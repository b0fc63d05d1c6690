"""The shipped models: a seeded evaluation of the F2C MV-SSM + latent policy under the demo's missing-view
conditions (experiments/bipedal/shipped.py CONDITIONS) gives the returns written in models/bipedal_latent_ppo.json
(same seeds, deterministic actions; tolerance for float differences), and those returns meet the demo's goals
(shipped.GOALS: every view >= 250, lidar missing >= 200, 1 / 2 views missing at random per step >= 150 / 100).

BipedalWalker episodes are chaotic: the last bit of a float32 matmul, which depends on the CPU's SIMD kernels,
can turn a walk into a fall (on an AMD AVX2 machine episode 0 with every view returns -50.0 where the recording
machine walks to 279.1). The JSON therefore holds one evaluation per float platform
(``experiments.bipedal.shipped.float_platform``): ``evaluation_platforms[<platform>]``, and ``evaluation`` (the
recording machine's) for any other; each must meet the goals."""
import json
from pathlib import Path

import pytest

from experiments.bipedal.shipped import CONDITIONS, GOALS, MODELS, evaluate_shipped, float_platform

TOLERANCE = 1.0   # return units per episode; identical on this machine, slack for other CPUs / BLAS
EPISODES = 2      # of the recorded 10 per condition


def _info() -> dict:
    return json.loads((MODELS / "bipedal_latent_ppo.json").read_text())


def _recorded() -> dict:
    """The evaluation recorded on this machine's float platform, else the recording machine's."""
    info = _info()
    return info.get("evaluation_platforms", {}).get(float_platform(), info["evaluation"])


def _all_recorded() -> list[dict]:
    info = _info()
    return [info["evaluation"], *info.get("evaluation_platforms", {}).values()]


def test_recorded_evaluation_covers_the_demo_conditions():
    for rec in _all_recorded():
        assert set(rec["by_condition"]) == set(CONDITIONS) == set(GOALS) and rec["episodes"] >= 10
        assert rec["goals"] == GOALS
        for name, r in rec["by_condition"].items():
            assert r["pattern"] == CONDITIONS[name] and len(r["returns"]) == rec["episodes"]


@pytest.mark.parametrize("condition", list(CONDITIONS))
def test_shipped_pair_reproduces_its_recorded_returns(condition):
    rec = _recorded()["by_condition"][condition]
    got = evaluate_shipped(conditions=[condition], episodes=EPISODES)[condition]
    # the same returns as recorded: with test_recorded_evaluation_meets_the_demo_goals, the goals hold here (a mean
    # over EPISODES = 2 would not say so: one fall in 10 episodes, as on AMD AVX2 with every view, sinks it)
    assert got["returns"] == pytest.approx(rec["returns"][:EPISODES], abs=TOLERANCE)


def test_recorded_evaluation_meets_the_demo_goals():
    for rec in _all_recorded():          # on every platform recorded
        for name, r in rec["by_condition"].items():
            assert r["mean"] >= GOALS[name], (name, r["mean"])


def test_shipped_files_are_loadable():
    from f2c_core.checkpoint import load_model
    from f2c_core.views import load_views
    model, ckpt = load_model(MODELS / "bipedal_f2c.pt", load_views(Path(MODELS).parent / "config" / "bipedal.yaml"))
    assert ckpt["method"] == "f2c" and model.cfg.latent_dim == 24
    assert (MODELS / "bipedal_expert_ppo.zip").exists()

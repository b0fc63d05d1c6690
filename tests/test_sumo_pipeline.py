"""Smoke run of the SUMO protocol (paper 5.2, D.2, Table 3): every stage (collect, pretrain, policy, evaluate) through
`python -m experiments.bipedal.protocol --config config/sumo_protocol.yaml --protocol smoke` at tiny budgets, then
the same command again, which must skip every finished unit. Checks what SUMO brings: 4 junction views of 21
numbers, one-hot multi-discrete actions in the data, the LSTM prior of the `sumo` preset (none for MVTCAE), the
policies' MultiDiscrete actions, and the Table 3 columns (1, 2 and 3 junctions missing)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from f2c_core.dataset import Trajectories

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def protocol(run_dir: Path, *extra: str) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "experiments.bipedal.protocol", "--config",
                           "config/sumo_protocol.yaml", "--protocol", "smoke", "--run-dir", str(run_dir),
                           "--no-progress", *extra], cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
    return proc


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("sumo_protocol")
    protocol(d)
    return d


def test_collected_data_has_the_junction_views_and_one_hot_actions(run_dir):
    traj = Trajectories.load(run_dir / "data" / "trajectories.npz")
    assert [v.name for v in traj.views] == ["junction_1", "junction_2", "junction_5", "junction_6"]
    assert all(traj.obs[v.name].shape[1:] == (21,) for v in traj.views)
    for v in traj.views:   # phase one-hot, duration, densities in [0, 1]
        x = traj.obs[v.name]
        assert ((x >= 0) & (x <= 1)).all() and (x[:, :4].sum(1) == 1).all()
    a = traj.actions
    assert a.shape[1] == 16 and set(np.unique(a)) <= {0.0, 1.0}
    assert (a.reshape(-1, 4, 4).sum(2) == 1).all()             # one phase per junction
    assert traj.masks.all() and len(traj) > 0


def test_pretrained_models_use_the_sumo_preset(run_dir):
    from f2c_core.checkpoint import load_model

    f2c, _ = load_model(run_dir / "pretrain" / "f2c_s0" / "best.pt")
    assert (f2c.cfg.latent_dim, f2c.cfg.transition, f2c.action_dim) == (84, "lstm", 16)
    mvtcae, _ = load_model(run_dir / "pretrain" / "mvtcae_s0" / "best.pt")
    assert mvtcae.cfg.transition == "none"                      # the method's preset wins over `sumo`
    cfg = json.loads((run_dir / "pretrain" / "slac_dropout_s0" / "metrics.json").read_text())["config"]
    assert cfg["view_dropout"] == 0.4 and cfg["seq_len"] == 10


def test_policies_act_on_the_phases(run_dir):
    from stable_baselines3 import PPO

    for unit in ("f2c_k1_s0", "vanilla_k1_s0"):
        final = json.loads((run_dir / "policy" / unit / "final.json").read_text())
        assert final["timesteps"] >= 128 and final["pattern"] == "random_k:1"
        model = PPO.load(final["checkpoint"], device="cpu")
        assert model.action_space.nvec.tolist() == [4, 4, 4, 4]
        assert model.observation_space.shape == (84,)


def test_results_tables_and_rerun_skips(run_dir):
    res = run_dir / "results"
    returns = (res / "returns.md").read_text()
    assert "SumoGrid2x2-v0" in returns and "| F2C | 1 |" in returns and "| Vanilla-RL | 1 |" in returns
    assert "## Named missing-view patterns" in returns and "`fixed:junction_6`" in returns   # E.2.2, evaluated
    recon = (res / "reconstruction.md").read_text()
    assert "1 missing view" in recon and "3 missing views" in recon and "4 missing" not in recon
    rows = json.loads((res / "reconstruction.json").read_text())
    assert {r["method"] for r in rows["rows"]} >= {"f2c", "slac_dropout", "mvtcae"}
    assert (res / "returns.png").stat().st_size > 0 and (res / "reconstruction.png").stat().st_size > 0
    again = protocol(run_dir, "--stages", "collect,pretrain,policy")
    assert "already complete" in again.stdout and "skipping" in again.stdout and "PPO from scratch" not in again.stdout


def test_ship_copies_the_pair_the_ros_service_loads(run_dir, tmp_path):
    from experiments.ship import ship
    from f2c_core.checkpoint import load_model
    from f2c_ros.latent_policy import LatentPolicy

    out = ship(run_dir, "f2c_k1_s0", "sumo", ["python -m experiments.bipedal.protocol ..."], models=tmp_path)
    model, _ = load_model(out["model"])
    assert model.cfg.latent_dim == 84 and model.cfg.transition == "lstm"
    policy = LatentPolicy.load(out["policy"])                    # finds the _vecnormalize.pkl beside it
    assert policy.vecnormalize is not None
    info = json.loads(Path(out["json"]).read_text())
    assert info["model"]["source"] == "pretrain/f2c_s0/best.pt" and info["policy"]["timesteps"] >= 128
    assert set(info["evaluation"]["by_missing_views"]) == {"0", "1"} and info["commands"]
    with pytest.raises(ValueError, match="Vanilla-RL"):
        ship(run_dir, "vanilla_k1_s0", "sumo", models=tmp_path)


def test_returns_of_policies_trained_on_a_pattern_mix(tmp_path):
    """A policy trained on a pattern mix (one policy for every k, like `random`) is tabled, plotted and compared."""
    from experiments.bipedal.evaluate import write_returns

    mix = "mix:none|random_k:1|random_k:2"
    results = [{"unit": f"{m}_x_s0", "method": m, "train_k": mix, "seed": 0,
                "by_k": {str(k): {"mean": base - 2 * k, "returns": [base - 2 * k], "clamp_steps": None}
                         for k in (0, 1, 2)}} for m, base in (("f2c", 30.0), ("vanilla", 25.0))]
    files = write_returns(results, [0, 1, 2], tmp_path, "SumoGrid2x2-v0")
    md = files["returns_md"].read_text()
    assert f"| F2C | {mix} | 1 | 30.0" in md and "| Vanilla-RL |" in md
    diffs = json.loads(files["returns_json"].read_text())["f2c_vs_best_baseline"]
    assert [d["eval_k"] for d in diffs] == [0, 1, 2] and diffs[1]["difference"] == pytest.approx(5.0)
    assert files["returns_png"].stat().st_size > 0


def test_named_patterns_get_their_own_returns_table(tmp_path):
    """evaluate.patterns (the last junction missing for whole episodes, E.2.2): a column per pattern, mean ± std over
    seeds; a method never evaluated under it has no row there; the CSV carries the pattern in its eval_k column."""
    from experiments.bipedal.evaluate import pattern_seed, write_returns

    last = "fixed:junction_6"
    results = [{"unit": f"f2c_k0_s{s}", "method": "f2c", "train_k": 0, "seed": s,
                "by_k": {"0": {"mean": 100.0, "returns": [100.0], "clamp_steps": None}},
                "by_pattern": {last: {"mean": 80.0 + 10 * s, "returns": [80.0 + 10 * s], "clamp_steps": None}}}
               for s in (0, 1)]
    results.append({"unit": "vanilla_k0_s0", "method": "vanilla", "train_k": 0, "seed": 0,
                    "by_k": {"0": {"mean": 70.0, "returns": [70.0], "clamp_steps": None}}})
    files = write_returns(results, [0], tmp_path, "SumoGrid2x2-v0")
    md = files["returns_md"].read_text()
    assert "## Named missing-view patterns" in md and f"`{last}`" in md
    section = md.split("## Named missing-view patterns")[1]
    assert "| F2C | 0 | 2 | 85.0 ± 5.0 |" in section and "Vanilla-RL" not in section   # not evaluated under it
    rows = json.loads(files["returns_json"].read_text())["pattern_rows"]
    assert [(r["method"], r["pattern"], r["per_seed"]) for r in rows] == [("f2c", last, [80.0, 90.0])]
    assert f"f2c,0,{last},85.0000" in files["returns_csv"].read_text()
    # its episodes are seeded apart from every random_k:k and the same for every policy
    assert pattern_seed(100000, last, 0) == pattern_seed(100000, last, 0) != pattern_seed(100000, last, 1)

"""The decoder_std sweep (experiments/bipedal/sweep.py) at smoke size: one pretrained unit per value, scored on
its validation episodes, cached on rerun."""
from __future__ import annotations

import json

from experiments.bipedal.collect import CollectConfig, run
from experiments.bipedal.sweep import run_sweep, sweep_dir


def test_sweep_smoke(tmp_path) -> None:
    run(CollectConfig(run_dir=tmp_path, timesteps=512, n_envs=1, checkpoint_every=256, record_checkpoints=2,
                      episodes_per_checkpoint=6, max_episode_steps=40, ppo_overrides={"n_steps": 256},
                      log_training=False, progress=False), log=lambda _m: None)
    rows = run_sweep(tmp_path, [1.0, 0.1], presets=["smoke"], progress=False, log=lambda _m: None)
    assert [r["decoder_std"] for r in rows] == [1.0, 0.1]
    assert [r["reconstruction_weight"] for r in rows] == [0.5, 0.5 / 0.1 ** 2]
    for r in rows:
        assert 0 <= r["active_dims"] <= r["latent_dim"] == 24
        assert sorted(r["probe_r2"]) == [0, 1, 2, 3, 4] and sorted(r["reconstruction"]) == [1, 2, 3, 4]
    cfgs = [json.loads((sweep_dir(tmp_path, v) / "pretrain" / "f2c_s0" / "metrics.json").read_text())["config"]
            for v in (1.0, 0.1)]
    assert [c["model"]["decoder_std"] for c in cfgs] == [1.0, 0.1]
    assert "| decoder_std |" in (tmp_path / "sweep" / "results.md").read_text()
    assert (tmp_path / "sweep" / "results.png").stat().st_size > 0
    lines: list[str] = []
    again = run_sweep(tmp_path, [1.0, 0.1], presets=["smoke"], progress=False, log=lines.append)
    assert again == rows
    assert sum("skipping" in m for m in lines) == 2 and sum("(cached)" in m for m in lines) == 2

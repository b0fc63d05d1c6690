"""Smoke runs of pipeline stages 2-4 and of the one-command protocol (paper 5.1, D.1, E.2.3) with tiny budgets.

Stages 2-4 run as the real CLIs (subprocesses) on a tiny trajectories.npz recorded here with random actions
through sim_bridges' wrappers (no PPO expert needed); the protocol test runs `--protocol smoke`, stage 1
(experiments.bipedal.collect with a 1k-step expert) included. Every stage is rerun to check it skips finished units.
"""
from __future__ import annotations

import csv
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments.bipedal.policy import parse_k, pattern_for_k, train_fill, unit_name
from f2c_core.dataset import Trajectories, split_episodes
from f2c_core.missing import RandomK, RandomKPerStep
from sim_bridges.bipedal.env import DEFAULT_SCENARIO, load_scenario, make_bipedal_env, view_means

ROOT = Path(__file__).resolve().parent.parent
MAX_STEPS = 40
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def _run(module: str, *args: str, ok: bool = True, timeout: int = 120) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", f"experiments.bipedal.{module}", *args], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=timeout)
    if ok:
        assert proc.returncode == 0, f"{module} {args} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def unit_files(root: Path, *patterns: str) -> dict[str, tuple[int, str]]:
    """(mtime_ns, sha256) of every file matching ``patterns`` under ``root``: the work of finished units. A rerun
    that skips them leaves this unchanged (no file rewritten); how long it took is not tested (loaded CI)."""
    out = {}
    for pattern in patterns:
        for p in sorted(root.glob(pattern)):
            if p.is_file():
                out[str(p.relative_to(root))] = (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
    return out


def record_random_trajectories(path: Path, episodes: int = 8, max_steps: int = MAX_STEPS, seed: int = 0
                               ) -> Trajectories:
    """Complete-view episodes with uniform random actions through make_bipedal_env (raw Dict views)."""
    scen = load_scenario(DEFAULT_SCENARIO)
    env = make_bipedal_env(DEFAULT_SCENARIO, "none", seed=seed, max_episode_steps=max_steps)
    rng = np.random.default_rng(seed)
    obs_l: dict[str, list] = {v.name: [] for v in scen.views}
    acts, rews, starts, dones = [], [], [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed * 1000 + ep)
        done, t = False, 0
        while not done:
            a = rng.uniform(-1, 1, scen.action_dim).astype(np.float32)
            for v in scen.views:
                obs_l[v.name].append(obs[v.name])
            acts.append(a)
            starts.append(t == 0)
            obs, r, term, trunc, _ = env.step(a)
            done = bool(term or trunc)
            rews.append(r)
            dones.append(done)
            t += 1
    env.close()
    traj = Trajectories(scen.views, {k: np.stack(v) for k, v in obs_l.items()}, np.stack(acts),
                        np.asarray(rews, np.float32), np.asarray(starts), np.asarray(dones))
    path.parent.mkdir(parents=True, exist_ok=True)
    traj.save(path)
    return traj


# ---------------------------------------------------------------------------------------------- patterns
def test_random_k_per_step_varies_k():
    mask = RandomKPerStep().sample(5000, 5, np.random.default_rng(0))
    k = (~mask).sum(1)
    counts = np.bincount(k, minlength=6)
    assert counts[5] == 0                                   # k in 0..V-1: one view always kept
    assert (np.abs(counts[:5] / 5000 - 0.2) < 0.03).all()   # uniform over 0..4
    assert (np.abs((~mask).mean(0) - 0.4) < 0.03).all()     # every view equally likely to go missing
    again = RandomKPerStep().sample(5000, 5, np.random.default_rng(0))
    assert (again == mask).all()                            # seeded
    assert ((~RandomKPerStep(2).sample(1000, 5, np.random.default_rng(1))).sum(1) <= 2).all()
    assert isinstance(pattern_for_k(3, 5), RandomK) and pattern_for_k(3, 5).k == 3
    assert parse_k("random") == "random" and parse_k("2") == 2
    with pytest.raises(Exception, match="random"):
        parse_k("two")
    spec = parse_k("mix:none|fixed:lidar|random_k:1")
    pat = pattern_for_k(spec, 5, [v.name for v in load_scenario(DEFAULT_SCENARIO).views])
    assert pat.spec == "mix:none|fixed:4|random_k:1"
    assert unit_name("f2c", spec, 0) == "f2c_mix-none-fixed-lidar-random_k-1_s0"
    assert unit_name("f2c", 2, 1) == "f2c_k2_s1" and unit_name("vanilla", "random", 0) == "vanilla_krandom_s0"
    with pytest.raises(Exception, match="pattern"):
        parse_k("mix:none|nope")


def test_random_k_per_step_in_env_varies_missing_views():
    env = make_bipedal_env(DEFAULT_SCENARIO, RandomKPerStep(), seed=3, representation="vanilla", max_episode_steps=300)
    env.reset(seed=3)
    n_missing = []
    for _ in range(200):
        _, _, term, trunc, info = env.step(env.action_space.sample())
        n_missing.append(int((~info["view_mask"]).sum()))
        if term or trunc:
            env.reset()
    assert set(n_missing) == {0, 1, 2, 3, 4}


# ---------------------------------------------------------------------------------------------- stages 2-4
@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("bipedal_pipeline")
    record_random_trajectories(run / "data" / "trajectories.npz")
    return run


@pytest.fixture(scope="module")
def pretrained(run_dir) -> Path:
    args = ["--run-dir", str(run_dir), "--methods", "f2c", "slac", "slac_dropout", "mvtcae", "cmc",
            "--seeds", "0", "1", "--preset", "smoke", "--no-progress"]
    first = _run("pretrain", *args, "--workers", "2")
    assert first.stdout.count("best val loss") == 10
    units = unit_files(run_dir, "pretrain/*/**/*")
    assert sum(name.endswith("best.pt") for name in units) == 10
    again = _run("pretrain", *args)
    assert again.stdout.count("done (metrics.json exists), skipping") == 10, again.stdout
    assert "0 trained now" in again.stdout and "best val loss" not in again.stdout
    assert unit_files(run_dir, "pretrain/*/**/*") == units     # nothing retrained or rewritten
    return run_dir


def test_pretrain_outputs_and_config_guard(pretrained):
    for m in ("f2c", "slac", "slac_dropout", "mvtcae", "cmc"):
        for s in (0, 1):
            unit = pretrained / "pretrain" / f"{m}_s{s}"
            assert (unit / "best.pt").exists() and (unit / "metrics.json").exists()
            cfg = json.loads((unit / "metrics.json").read_text())["config"]
            assert cfg["seed"] == s and cfg["max_steps"] == 30            # the smoke preset went through
    assert json.loads((pretrained / "pretrain" / "slac_dropout_s0" / "metrics.json").read_text()
                      )["config"]["view_dropout"] == 0.4
    summary = json.loads((pretrained / "pretrain" / "summary.json").read_text())
    assert len(summary["units"]) == 10
    bad = _run("pretrain", "--run-dir", str(pretrained), "--methods", "f2c", "--seeds", "0", "--preset", "smoke",
               "--set", "lr=1e-3", "--no-progress", ok=False)
    assert bad.returncode != 0 and "different config" in bad.stderr


@pytest.fixture(scope="module")
def policies(pretrained) -> Path:
    common = ["--run-dir", str(pretrained), "--protocol", "smoke", "--no-progress"]
    _run("policy", "--method", "f2c", "--k", "random", "--seed", "0", "1", *common)
    for m in ("slac", "slac_dropout", "mvtcae", "cmc"):
        _run("policy", "--method", m, "--k", "random", "--seed", "0", *common)
    _run("policy", "--method", "vanilla", "--k", "random", "1", "--seed", "0", *common)
    return pretrained


def test_policy_checkpoints_resume_and_skip(policies):
    unit = policies / "policy" / "f2c_krandom_s0"
    final = json.loads((unit / "final.json").read_text())
    assert final["timesteps"] == 256 and final["pattern"] == "random_k_per_step"
    assert {p.name for p in unit.glob("ppo_*_steps.zip")} == {"ppo_0_steps.zip", "ppo_128_steps.zip",
                                                               "ppo_256_steps.zip"}
    run = json.loads((unit / "run.json").read_text())
    assert run["representation"] == "pretrain/f2c_s0/best.pt" and run["ppo"]["n_steps"] == 64
    assert run["ppo"]["gamma"] == 0.999                    # the zoo value the smoke block does not override
    from stable_baselines3 import PPO

    opt = PPO.load(unit / "ppo_256_steps.zip", device="cpu").policy.optimizer.defaults
    assert opt["eps"] == pytest.approx(1e-5) and opt["fused"]   # fused Adam keeps SB3's eps, not torch's 1e-8
    skip = _run("policy", "--method", "f2c", "--k", "random", "--seed", "0", "--run-dir", str(policies),
                "--protocol", "smoke", "--no-progress")
    assert "already done" in skip.stdout
    more = _run("policy", "--method", "f2c", "--k", "random", "--seed", "1", "--run-dir", str(policies),
                "--protocol", "smoke", "--timesteps", "384", "--no-progress")
    assert "resuming from ppo_256_steps.zip (256 timesteps) for 128 more" in more.stdout
    assert json.loads((policies / "policy" / "f2c_krandom_s1" / "final.json").read_text())["timesteps"] == 384
    bad = _run("policy", "--method", "f2c", "--k", "random", "--seed", "1", "--run-dir", str(policies),
               "--protocol", "smoke", "--timesteps", "512", "--set", "ppo.n_epochs=3", "--no-progress", ok=False)
    assert bad.returncode != 0 and "different settings" in bad.stderr
    missing = _run("policy", "--method", "cmc_dropout", "--k", "0", "--run-dir", str(policies), "--protocol",
                   "smoke", "--no-progress", ok=False)
    assert missing.returncode != 0 and "run stage 2 first" in missing.stderr


def test_policy_tensorboard_keys(policies):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (events,) = list((policies / "policy" / "f2c_krandom_s0" / "tb").rglob("events.out.tfevents.*"))
    ea = EventAccumulator(str(events))
    ea.Reload()
    tags = set(ea.Tags()["scalars"])
    assert {"charts/episodic_return", "charts/episodic_length", "rollout/ep_rew_mean", "train/value_loss",
            "time/fps"} <= tags


def test_vanilla_fill_is_train_split_mean(run_dir):
    traj = Trajectories.load(run_dir / "data" / "trajectories.npz")
    fill = train_fill(run_dir / "data" / "trajectories.npz", 1, 0.2)
    train_eps, val_eps = split_episodes(traj, 0.2, 1)
    assert val_eps
    expected = view_means(traj, train_eps)
    for name, v in expected.items():
        np.testing.assert_allclose(fill[name], v)


def test_evaluate_tables_and_plots(policies):
    args = ["--run-dir", str(policies), "--protocol", "smoke", "--no-progress",
            "--set", "reconstruction.methods=[f2c, slac, slac_dropout, mvtcae]"]
    out = _run("evaluate", *args).stdout
    res = policies / "results"
    for name in ("returns.csv", "returns.md", "returns.json", "returns.png", "reconstruction.csv",
                 "reconstruction.md", "reconstruction.json", "reconstruction.png"):
        assert (res / name).exists() and (res / name).stat().st_size > 0, name
    with open(res / "returns.csv") as f:
        rows = list(csv.DictReader(f))
    # 6 methods with random-k policies + vanilla trained at k=1, each at k = 0..4
    assert len(rows) == 7 * 5
    f2c = [r for r in rows if r["method"] == "f2c"]
    assert [int(r["eval_k"]) for r in f2c] == [0, 1, 2, 3, 4] and all(r["n_seeds"] == "2" for r in f2c)
    assert all(np.isfinite(float(r["mean_return"])) for r in rows)
    md = (res / "returns.md").read_text()
    assert "| F2C | random | 2 |" in md and "Vanilla-RL" in md and "SLAC+Dropout" in md
    rec = json.loads((res / "reconstruction.json").read_text())
    assert [r["method"] for r in rec["rows"]] == ["f2c", "slac", "slac_dropout", "mvtcae"]
    assert all(r["seeds"] == [0, 1] for r in rec["rows"])
    assert all(np.isfinite(r[f"k{k}_mean"]) for r in rec["rows"] for k in (1, 2, 3, 4))
    assert "validation split" in rec["data"]       # no expert checkpoints here: each seed's validation split
    rmd = (res / "reconstruction.md").read_text()
    assert "4 missing views" in rmd and "MVTCAE" in rmd
    # rerun: everything cached (no evaluation file rewritten; the tables are written again from the cache)
    cached = unit_files(policies, "eval/**/*")
    assert sum(name.startswith("eval/returns/") for name in cached) == 8
    again = _run("evaluate", *args).stdout
    assert again.count("cached") == 8 + 8, again   # 8 policies, 4 methods x 2 seeds
    assert unit_files(policies, "eval/**/*") == cached
    # seeded: evaluating again from scratch reproduces the returns
    first = json.loads((policies / "eval" / "returns" / "f2c_krandom_s0.json").read_text())
    (policies / "eval" / "returns" / "f2c_krandom_s0.json").unlink()
    _run("evaluate", *args, "--units", "f2c_krandom_s0", "--skip-reconstruction")
    second = json.loads((policies / "eval" / "returns" / "f2c_krandom_s0.json").read_text())
    assert first["by_k"] == second["by_k"]
    assert "f2c_krandom_s0" in out


# ---------------------------------------------------------------------------------------------- protocol
def test_protocol_smoke_end_to_end(tmp_path):
    run = tmp_path / "proto"
    args = ["--protocol", "smoke", "--run-dir", str(run), "--no-progress"]
    out = _run("protocol", *args, timeout=150).stdout
    assert "PPO from scratch for 1024 timesteps" in out                   # stage 1 ran collect
    assert (run / "data" / "trajectories.npz").exists() and (run / "data" / "held_out.npz").exists()
    for f in ("returns.md", "returns.csv", "returns.png", "reconstruction.md", "reconstruction.csv"):
        assert (run / "results" / f).exists(), f
        assert f"{run / 'results' / f}" in out                            # printed where the results are
    rec = json.loads((run / "results" / "reconstruction.json").read_text())
    assert rec["data"].endswith("held_out.npz")
    work = unit_files(run, "ppo/**/*", "data/**/*", "pretrain/*/**/*", "policy/*/**/*", "eval/**/*")
    assert any(n.startswith("pretrain/") for n in work) and any(n.startswith("policy/") for n in work)
    again = _run("protocol", *args, timeout=150).stdout
    assert "skipping training" in again and "[record] already complete" in again
    assert again.count("done (metrics.json exists), skipping") == 4
    assert again.count("[policy]") == 3 and again.count("already done (256 >= 256") == 3
    assert "reconstruction f2c_s0: cached" in again
    # every stage skipped every unit: no expert, data, checkpoint, policy or evaluation file rewritten
    assert unit_files(run, "ppo/**/*", "data/**/*", "pretrain/*/**/*", "policy/*/**/*", "eval/**/*") == work


def test_protocol_dry_run_and_help():
    out = _run("protocol", "--protocol", "full", "--dry-run").stdout
    assert "# 25 pretraining units, 150 policy units x 3000000 timesteps" in out
    out = _run("protocol", "--protocol", "reduced", "--dry-run").stdout
    assert "# 15 pretraining units, 18 policy units x 500000 timesteps" in out
    out = _run("protocol", "--protocol", "paper", "--dry-run").stdout
    assert "# 15 pretraining units, 54 policy units x 1500000 timesteps" in out
    bad = _run("protocol", "--protocol", "nope", "--dry-run", ok=False)
    assert bad.returncode != 0 and "available" in bad.stderr
    for module in ("pretrain", "policy", "evaluate", "protocol"):
        assert "usage" in _run(module, "--help").stdout


def test_policy_units_take_ks_per_method():
    from experiments.bipedal.protocol import policy_units
    p = {"methods": ["f2c", "slac", "vanilla"], "seeds": [0, 1], "ks": {"f2c": [0, 1], "default": [2]}}
    assert policy_units(p) == [("f2c", 0, 0), ("f2c", 0, 1), ("f2c", 1, 0), ("f2c", 1, 1), ("slac", 2, 0),
                               ("slac", 2, 1), ("vanilla", 2, 0), ("vanilla", 2, 1)]
    assert policy_units({**p, "ks": [3, "random"]})[:2] == [("f2c", 3, 0), ("f2c", 3, 1)]
    with pytest.raises(ValueError, match="cmc"):
        policy_units({**p, "ks": {"cmc": [2]}})


def test_stage1_from_links_another_run_and_refuses_to_mix(tmp_path):
    from experiments.bipedal.protocol import reuse_stage1

    src = tmp_path / "src"
    (src / "ppo").mkdir(parents=True)
    (src / "ppo" / "ppo_100_steps.zip").write_bytes(b"zip")
    (src / "data").mkdir()
    (src / "data" / "trajectories.npz").write_bytes(b"npz")
    (src / "data" / "manifest.json").write_text('{"request": 1}')
    with pytest.raises(FileNotFoundError, match="no finished stage 1"):
        reuse_stage1(tmp_path / "nothing", tmp_path / "a")
    run = tmp_path / "run"
    reuse_stage1(src, run, log=lambda s: None)
    assert (run / "ppo").is_symlink() and (run / "ppo" / "ppo_100_steps.zip").read_bytes() == b"zip"
    assert os.stat(run / "data" / "trajectories.npz").st_ino == os.stat(src / "data" / "trajectories.npz").st_ino
    reuse_stage1(src, run, log=lambda s: None)                      # again: nothing changes
    other = tmp_path / "other"
    (other / "data").mkdir(parents=True)
    (other / "data" / "manifest.json").write_text('{"request": 2}')
    with pytest.raises(ValueError, match="other trajectories"):
        reuse_stage1(src, other, log=lambda s: None)


def _unit_or_fail(x: int) -> int:
    if x == 2:
        raise ValueError("unit two broke")
    return 10 * x


def test_run_units_reports_a_failure_at_once_and_finishes_the_others():
    from experiments.bipedal.parallel import run_units

    done, lines = {}, []
    with pytest.raises(RuntimeError, match=r"1 demo unit\(s\) failed.*u2: ValueError: unit two broke"):
        run_units(_unit_or_fail, {f"u{i}": i for i in range(4)}, 2, done.__setitem__, lines.append, "demo")
    assert done == {"u0": 0, "u1": 10, "u2": None, "u3": 30}
    assert lines == ["[demo] u2: FAILED (ValueError: unit two broke); the other units go on"]


def test_a_fixed_k_policy_killed_mid_run_resumes_where_it_stopped(pretrained, tmp_path):
    """The paper's protocol trains one policy per fixed k. SIGKILL such a unit once it has saved a checkpoint
    past 0; the same command then resumes from the latest checkpoint (not from scratch) and finishes the unit."""
    import shutil
    import signal
    import time

    run = tmp_path / "run"
    (run / "pretrain").mkdir(parents=True)
    shutil.copytree(pretrained / "pretrain" / "f2c_s0", run / "pretrain" / "f2c_s0")
    (run / "data").mkdir()
    (run / "data" / "trajectories.npz").symlink_to(pretrained / "data" / "trajectories.npz")
    args = ["--method", "f2c", "--k", "2", "--seed", "0", "--run-dir", str(run), "--protocol", "smoke",
            "--timesteps", "8192", "--set", "checkpoint_every=128", "--no-progress"]
    unit = run / "policy" / "f2c_k2_s0"
    proc = subprocess.Popen([sys.executable, "-m", "experiments.bipedal.policy", *args], cwd=ROOT, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if any(int(p.name.split("_")[1]) > 0 for p in unit.glob("ppo_*_steps.zip")):   # the zip comes last
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the unit finished before it could be killed:\n" + proc.stdout.read()
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert not (unit / "final.json").exists()
    saved = sorted(int(p.name.split("_")[1]) for p in unit.glob("ppo_*_steps.zip"))
    assert saved[0] == 0 and saved[-1] > 0 and saved[-1] < 8192
    again = _run("policy", *args)
    assert f"resuming from ppo_{saved[-1]}_steps.zip" in again.stdout and "from scratch" not in again.stdout
    final = json.loads((unit / "final.json").read_text())
    assert final["timesteps"] >= 8192 and final["pattern"] == "random_k:2"
    assert final["trained_this_run"] == final["timesteps"] - saved[-1]


def test_warm_start_begins_at_the_given_policy_and_counts_from_zero(policies):
    """init_from: a new unit starts from another policy's parameters and observation statistics (the demo
    policy: a complete-view policy retrained with views missing), with its own timesteps from 0."""
    import pickle

    from stable_baselines3 import PPO

    src = policies / "policy" / "f2c_krandom_s0" / "ppo_256_steps.zip"
    spec = "mix:none|fixed:lidar"
    out = _run("policy", "--method", "f2c", "--k", spec, "--seed", "0", "--run-dir", str(policies),
               "--protocol", "smoke", "--set", f"init_from={src}", "--no-progress")
    assert "warm-started from" in out.stdout and "from scratch" not in out.stdout
    unit = policies / "policy" / "f2c_mix-none-fixed-lidar_s0"
    start, init = PPO.load(unit / "ppo_0_steps.zip", device="cpu"), PPO.load(src, device="cpu")
    for a, b in zip(start.policy.parameters(), init.policy.parameters(), strict=True):
        assert np.array_equal(a.detach().numpy(), b.detach().numpy())
    with open(unit / "ppo_0_steps_vecnormalize.pkl", "rb") as f0, \
            open(src.with_name("ppo_256_steps_vecnormalize.pkl"), "rb") as f1:
        assert np.array_equal(pickle.load(f0).obs_rms.mean, pickle.load(f1).obs_rms.mean)
    final = json.loads((unit / "final.json").read_text())
    assert final["timesteps"] == 256 and final["pattern"] == "mix:none|fixed:4"
    assert json.loads((unit / "run.json").read_text())["init_from"] == str(src)
    missing = policies / "policy" / "nowhere.zip"
    bad = _run("policy", "--method", "f2c", "--k", "3", "--seed", "0", "--run-dir", str(policies), "--protocol",
               "smoke", "--set", f"init_from={missing}", "--no-progress", ok=False)
    assert bad.returncode != 0 and "warm start: need" in bad.stderr and "Traceback" not in bad.stderr

"""Ship a trained latent policy into models/ and check the shipped models' returns.

    python -m experiments.bipedal.shipped export --unit runs/shipped_demo/policy/f2c_krandom_s0 \
        --baseline runs/shipped_demo/policy/vanilla_krandom_s0 --episodes 10
    python -m experiments.bipedal.shipped select --unit RUN/policy/<unit> --min-steps 1000000
    python -m experiments.bipedal.shipped evaluate            # re-run the recorded seeded evaluation

``select`` scores checkpoints of a unit on VALIDATION episodes (seeds from :data:`SELECT_SEED`, never the
evaluation's) under the four conditions and names the one closest to meeting every goal (the highest
min over conditions of mean return - goal); ``export --checkpoint STEPS`` ships that one.

``export`` copies the unit's latest PPO checkpoint (+ VecNormalize statistics) to
``models/bipedal_latent_ppo.zip`` / ``_vecnormalize.pkl``, and writes ``models/bipedal_latent_ppo.json`` with
the commands that produced it and a seeded evaluation of the shipped pair (``models/bipedal_f2c.pt`` + policy)
under the demo's four conditions (:data:`CONDITIONS`: every view, lidar missing for the whole episode, 1 and 2
views missing at random per step), against the goals of :data:`GOALS`, and of a baseline policy unit (Vanilla-RL
trained the same way) on the same episodes. ``evaluate`` re-runs the shipped pair's evaluation and compares.
The ROS demo (config/bipedal_ros.yaml) uses exactly these files.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
VIEWS = ROOT / "config" / "bipedal.yaml"
EVAL_SEED = 424242


def float_platform() -> str:
    """What decides this machine's float32 rounding in the evaluation: the CPU vendor and the widest SIMD level
    numpy and torch dispatch to (e.g. ``AMD AVX2``). BipedalWalker episodes are chaotic: a last-bit difference in
    the belief's matmuls can turn a walk into a fall, so recorded returns are reproducible per platform only."""
    import torch
    from numpy._core._multiarray_umath import __cpu_features__ as features

    vendor = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("vendor_id"):
                    vendor = {"AuthenticAMD": "AMD", "GenuineIntel": "Intel"}.get(line.split(":")[1].strip(), "other")
                    break
    except OSError:
        pass
    simd = "AVX512" if features.get("AVX512F") else "AVX2" if features.get("AVX2") else "SSE"
    return f"{vendor} {simd} (torch {torch.backends.cpu.get_cpu_capability()})"
SELECT_SEED = 515151
"""Base seed of the checkpoint-selection episodes (:func:`select_checkpoint`): disjoint from EVAL_SEED's."""
CONDITIONS: dict[str, str] = {"all views": "none", "lidar missing": "fixed:lidar",
                              "1 missing per step": "random_k:1", "2 missing per step": "random_k:2"}
"""The demo's evaluation conditions: name -> missing-view pattern (f2c_core.missing)."""
GOALS: dict[str, float] = {"all views": 250.0, "lidar missing": 200.0, "1 missing per step": 150.0,
                           "2 missing per step": 100.0}
"""Mean return over the seeded episodes that the shipped pair must reach under each condition."""


def evaluate_policy(policy_zip: Path, vecnormalize: Path, representation: str | Path,
                    fill: Mapping[str, np.ndarray] | None = None, conditions: Sequence[str] = tuple(CONDITIONS),
                    episodes: int = 3, seed: int = EVAL_SEED, max_episode_steps: int | None = None
                    ) -> dict[str, dict]:
    """Deterministic returns of a policy on a representation (a checkpoint or ``vanilla``): ``episodes`` seeded
    episodes per condition; condition i's episode e starts from seed + 1000 i + e (simulator and masks)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from sim_bridges.bipedal.env import make_bipedal_env

    torch.set_num_threads(1)
    policy = PPO.load(str(policy_zip), device="cpu")
    out: dict[str, dict] = {}
    for name in conditions:
        i = list(CONDITIONS).index(name)
        env = make_bipedal_env(VIEWS, CONDITIONS[name], seed=seed, representation=representation, fill=fill,
                               max_episode_steps=max_episode_steps)
        vn = VecNormalize.load(str(vecnormalize), DummyVecEnv([lambda env=env: env]))
        vn.training, vn.norm_reward = False, False
        returns = []
        for ep in range(episodes):
            obs, _ = env.reset(seed=seed + 1000 * i + ep)
            ret, done = 0.0, False
            while not done:
                action, _ = policy.predict(vn.normalize_obs(np.asarray(obs)[None]), deterministic=True)
                obs, r, term, trunc, _ = env.step(action[0])
                ret += float(r)
                done = bool(term or trunc)
            returns.append(round(ret, 3))
        env.close()
        out[name] = {"pattern": CONDITIONS[name], "returns": returns, "mean": float(np.mean(returns)),
                     "std": float(np.std(returns))}
    return out


def evaluate_shipped(models: Path = MODELS, conditions: Sequence[str] = tuple(CONDITIONS), episodes: int = 3,
                     seed: int = EVAL_SEED, max_episode_steps: int | None = None) -> dict[str, dict]:
    """:func:`evaluate_policy` of the shipped F2C MV-SSM + latent policy."""
    return evaluate_policy(models / "bipedal_latent_ppo.zip", models / "bipedal_latent_ppo_vecnormalize.pkl",
                           models / "bipedal_f2c.pt", None, conditions, episodes, seed, max_episode_steps)


def _unit_checkpoint(unit: Path, steps: int | None) -> Any:
    """The unit's checkpoint of ``steps`` timesteps (None: the final one of a finished unit)."""
    from experiments.bipedal.policy import latest_policy
    from experiments.rl_training import list_checkpoints

    if steps is None:
        return latest_policy(unit)
    found = [c for c in list_checkpoints(unit) if c.steps == int(steps)]
    if not found:
        raise FileNotFoundError(f"{unit}: no checkpoint of {steps} timesteps; have "
                                f"{[c.steps for c in list_checkpoints(unit)]}")
    return found[0]


def evaluate_unit(unit: Path, episodes: int, seed: int = EVAL_SEED, steps: int | None = None) -> dict[str, dict]:
    """:func:`evaluate_policy` of a policy unit's checkpoint (``steps``; None: the final one), with the unit's
    representation and Vanilla-RL fill values."""
    from experiments.bipedal.policy import resolve_in_run, train_fill

    ckpt = _unit_checkpoint(unit, steps)
    meta = json.loads((unit / "run.json").read_text())
    run_dir = unit.parent.parent
    fill = train_fill(Path(resolve_in_run(meta["data"], run_dir)), int(meta["seed"]), float(meta["val_fraction"]))
    return evaluate_policy(ckpt.zip_path, ckpt.vecnormalize_path, resolve_in_run(meta["representation"], run_dir),
                           fill, episodes=episodes, seed=seed)


def goal_margin(ev: Mapping[str, dict]) -> float:
    """min over conditions of (mean return - goal): >= 0 when every goal is met."""
    return min(r["mean"] - GOALS[n] for n, r in ev.items())


def select_checkpoint(unit: Path, episodes: int = 5, min_steps: int = 0, every: int = 0, log: Any = print
                      ) -> dict[str, Any]:
    """Score the checkpoints of ``unit`` from ``min_steps`` on (with ``every``: the first one past each multiple of
    ``every`` timesteps, and the last), on ``episodes`` validation episodes per condition
    (seeds from :data:`SELECT_SEED`), and return the one with the highest :func:`goal_margin` (written to
    ``unit/selection.json`` with every score)."""
    from experiments.rl_training import list_checkpoints

    rows = []
    cands = [c for c in list_checkpoints(unit) if c.steps >= min_steps]
    if every > 0 and cands:
        cands = [c for i, c in enumerate(cands) if i == 0 or i == len(cands) - 1
                 or c.steps // every != cands[i - 1].steps // every]
    for c in cands:
        ev = evaluate_unit(unit, episodes, SELECT_SEED, c.steps)
        rows.append({"steps": c.steps, "margin": goal_margin(ev), "means": {n: r["mean"] for n, r in ev.items()}})
        log(f"[select] {c.steps:>9,} steps: " + ", ".join(f"{n} {m:.1f}" for n, m in rows[-1]["means"].items())
            + f" | margin {rows[-1]['margin']:+.1f}")
    if not rows:
        raise FileNotFoundError(f"{unit}: no checkpoint with >= {min_steps} timesteps")
    best = max(rows, key=lambda r: r["margin"])
    out = {"seed": SELECT_SEED, "episodes": episodes, "min_steps": min_steps, "every": every,
           "chosen_steps": best["steps"], "rows": rows}
    (unit / "selection.json").write_text(json.dumps(out, indent=1) + "\n")
    return out


def _summary(ev: Mapping[str, dict], goals: Mapping[str, float] | None = None) -> str:
    return "; ".join(f"{n}: {r['mean']:.1f} +- {r['std']:.1f}" + ("" if goals is None else
                     f" (goal {goals[n]:.0f}: {'met' if r['mean'] >= goals[n] else 'NOT met'})")
                     for n, r in ev.items())


def export(unit: Path, episodes: int, baseline: Path | None = None, models: Path = MODELS,
           steps: int | None = None, baseline_steps: int | None = None) -> dict[str, Any]:
    """Copy the F2C policy unit's checkpoint (``steps``; None: the final one) and the MV-SSM it was trained on into
    ``models``, evaluate the pair under :data:`CONDITIONS` (and ``baseline`` on the same episodes), write
    ``bipedal_latent_ppo.json``."""
    from experiments.bipedal.policy import resolve_in_run

    ckpt = _unit_checkpoint(unit, steps)
    meta = json.loads((unit / "run.json").read_text())
    if meta.get("method") != "f2c":
        raise ValueError(f"{unit}: the shipped policy acts on the F2C latent; this unit's method is "
                         f"{meta.get('method')!r}")
    representation = Path(resolve_in_run(meta["representation"], unit.parent.parent))
    final = unit / "final.json"
    trained = int(json.loads(final.read_text())["timesteps"]) if final.exists() else int(ckpt.steps)
    previous = models / "bipedal_latent_ppo.json"
    init = meta.get("init_from")
    init_info = None
    if init:
        init_info = {"path": init, "copy": str(unit / "ppo_0_steps.zip")}
        if Path(init).resolve() == (models / "bipedal_latent_ppo.zip").resolve() and previous.exists():
            old = json.loads(previous.read_text())   # the shipped policy this one was warm-started from
            if old.get("unit") == str(unit):         # re-exporting the same unit: keep what it recorded
                init_info = old.get("warm_start") or init_info
            else:
                init_info.update({k: old.get(k) for k in ("what", "unit", "timesteps", "train_missing_views",
                                                          "commands")})
    if representation.resolve() != (models / "bipedal_f2c.pt").resolve():
        shutil.copyfile(representation, models / "bipedal_f2c.pt")
    shutil.copyfile(ckpt.zip_path, models / "bipedal_latent_ppo.zip")
    shutil.copyfile(ckpt.vecnormalize_path, models / "bipedal_latent_ppo_vecnormalize.pkl")
    t0 = time.perf_counter()
    ev = evaluate_shipped(models, episodes=episodes)
    run_dir = unit.parent.parent
    info: dict[str, Any] = {
        "what": "PPO (SB3 checkpoint) on the frozen F2C belief mean (models/bipedal_f2c.pt) for BipedalWalker-v3",
        "unit": str(unit), "representation": str(representation), "timesteps": int(ckpt.steps),
        "train_missing_views": meta.get("pattern"), "warm_start": init_info,
        "commands": [
            f"python -m experiments.bipedal.policy --run-dir {run_dir} --method f2c --k '{meta.get('k')}' --seed "
            f"{meta.get('seed')} --timesteps {trained}" + (f" --set init_from={init}" if init else "")
            + (f"  (the shipped checkpoint: {ckpt.steps} steps)" if trained != ckpt.steps else ""),
            f"python -m experiments.bipedal.shipped export --unit {unit}"
            + (f" --checkpoint {steps}" if steps is not None else "")
            + (f" --baseline {baseline}" if baseline else "")
            + (f" --baseline-checkpoint {baseline_steps}" if baseline_steps is not None else "")
            + f" --episodes {episodes}",
        ],
        "evaluation": {"seed": EVAL_SEED, "episodes": episodes, "deterministic": True, "by_condition": ev,
                       "goals": GOALS, "seconds": round(time.perf_counter() - t0, 1)},
    }
    if baseline is not None:
        bmeta = json.loads((baseline / "run.json").read_text())
        info["baseline"] = {"unit": str(baseline), "method": bmeta["method"], "pattern": bmeta.get("pattern"),
                            "timesteps": int(_unit_checkpoint(baseline, baseline_steps).steps),
                            "by_condition": evaluate_unit(baseline, episodes, steps=baseline_steps)}
    (models / "bipedal_latent_ppo.json").write_text(json.dumps(info, indent=1) + "\n")
    return info


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    e = sub.add_parser("export", help="copy a policy unit's latest checkpoint into models/ and evaluate it")
    e.add_argument("--unit", type=Path, required=True, help="RUN/policy/<unit> directory of the F2C policy")
    e.add_argument("--baseline", type=Path, default=None, help="RUN/policy/<unit> of a baseline evaluated beside it")
    e.add_argument("--episodes", type=int, default=10)
    e.add_argument("--checkpoint", type=int, default=None, metavar="STEPS",
                   help="ship the unit's checkpoint of STEPS timesteps (from `select`); default: its final one")
    e.add_argument("--baseline-checkpoint", type=int, default=None, metavar="STEPS",
                   help="the baseline unit's checkpoint of STEPS timesteps; default: its final one")
    c = sub.add_parser("select", help="score a unit's checkpoints on validation episodes, name the best")
    c.add_argument("--unit", type=Path, required=True, help="RUN/policy/<unit> directory")
    c.add_argument("--episodes", type=int, default=5, help="validation episodes per condition and checkpoint")
    c.add_argument("--min-steps", type=int, default=0, help="skip checkpoints before this many timesteps")
    c.add_argument("--every", type=int, default=0, help="score one checkpoint per this many timesteps (0: all)")
    v = sub.add_parser("evaluate", help="re-run the recorded evaluation of the shipped models")
    v.add_argument("--episodes", type=int, help="default: as recorded")
    v.add_argument("--write", action="store_true",
                   help="write this evaluation into models/bipedal_latent_ppo.json (the demo's conditions)")
    v.add_argument("--write-platform", action="store_true",
                   help="record this evaluation as THIS float platform's (float_platform()) in the JSON's "
                        "evaluation_platforms, which tests/test_shipped_models.py reproduces on that platform")
    args = p.parse_args(argv)
    if args.cmd == "select":
        try:
            sel = select_checkpoint(args.unit, args.episodes, args.min_steps, args.every)
        except FileNotFoundError as e:
            raise SystemExit(f"error: {e}") from None
        print(f"chosen: {sel['chosen_steps']} timesteps (written to {args.unit / 'selection.json'})")
        return 0
    if args.cmd == "export":
        info = export(args.unit, args.episodes, args.baseline, steps=args.checkpoint,
                      baseline_steps=args.baseline_checkpoint)
        print("F2C (shipped): " + _summary(info["evaluation"]["by_condition"], GOALS))
        if "baseline" in info:
            print(f"{info['baseline']['method']} (baseline): " + _summary(info["baseline"]["by_condition"]))
        print(f"wrote {MODELS / 'bipedal_latent_ppo.json'}")
        return 0
    info = json.loads((MODELS / "bipedal_latent_ppo.json").read_text())
    recorded = info["evaluation"]
    n = args.episodes or recorded["episodes"]
    t0 = time.perf_counter()
    ev = evaluate_shipped(episodes=n)
    if args.write:
        info["evaluation"] = {"seed": EVAL_SEED, "episodes": n, "deterministic": True, "by_condition": ev,
                              "goals": GOALS, "seconds": round(time.perf_counter() - t0, 1)}
        info["commands"] = [*info.get("commands", []), f"python -m experiments.bipedal.shipped evaluate --episodes {n} "
                            "--write"]
        (MODELS / "bipedal_latent_ppo.json").write_text(json.dumps(info, indent=1) + "\n")
    if args.write_platform:
        plat = float_platform()
        info.setdefault("evaluation_platforms", {})[plat] = {
            "seed": EVAL_SEED, "episodes": n, "deterministic": True, "by_condition": ev, "goals": GOALS,
            "seconds": round(time.perf_counter() - t0, 1), "date": time.strftime("%Y-%m-%d"),
            "command": f"python -m experiments.bipedal.shipped evaluate --episodes {n} --write-platform"}
        (MODELS / "bipedal_latent_ppo.json").write_text(json.dumps(info, indent=1) + "\n")
        print(f"recorded as the evaluation of {plat}")
    for name, r in ev.items():
        rec = recorded.get("by_condition", {}).get(name, {}).get("mean")
        print(f"{name}: mean return {r['mean']:.1f} +- {r['std']:.1f} (recorded {rec}, goal {GOALS[name]:.0f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

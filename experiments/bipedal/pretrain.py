"""Stage 2 of the BipedalWalker pipeline (paper appendix D.1 step 2): pretrain every representation method on the
complete-view trajectories of stage 1, for several seeds.

    python -m experiments.bipedal.pretrain --run-dir runs/bipedal --methods f2c slac slac_dropout mvtcae cmc \\
        --seeds 0 1 2 3 4 --workers 2

One unit = (method, seed), trained by :func:`f2c_core.train.train` with the presets ``[*--preset, <method>]`` of
``config/train.yaml`` (f2c: Eq. 10; slac: Eq. 7; slac_dropout / cmc_dropout: view dropout 0.4, E.1.4; mvtcae:
Eq. 3, no transition; cmc: pairwise contrastive) and ``seed=<seed>``, into ``RUN/pretrain/<method>_s<seed>/``:
``best.pt`` (lowest validation loss: the checkpoint stages 3 and 4 use, as the paper saves "the weights of the
model when the loss evaluated with validation set is at its minimum"), ``last.pt``, ``metrics.json``, ``tb/``.
The train/validation split (0.8/0.2 by episodes) is seeded by the unit's seed.

Resuming: a unit whose ``metrics.json`` exists is finished and skipped (its recorded config must equal the one
requested, else the command stops with the difference); an unfinished unit (interrupted: no metrics.json) continues
from its last validation (``resume.pt``, f2c_core.train: the same parameters as an uninterrupted run).
``RUN/pretrain/summary.json`` lists every unit.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from experiments.bipedal.parallel import run_units
from f2c_core.train import DEFAULT_CONFIG, load_config

METHODS = ("f2c", "slac", "slac_dropout", "slac_dropout_02", "slac_dropout_06", "mvtcae", "cmc", "cmc_dropout")
"""Pretraining methods = presets of config/train.yaml (paper 5.1 baselines and the E.1.4 dropout variants:
slac_dropout = drop rate 0.4, slac_dropout_02 / _06 = 0.2 / 0.6, the rates E.1.4 searches)."""
DEFAULT_METHODS = ("f2c", "slac", "slac_dropout", "mvtcae", "cmc")

IGNORED_CONFIG_KEYS = ("threads",)
"""Config fields that may differ between a finished unit and a rerun (they do not change the result)."""


def unit_name(method: str, seed: int) -> str:
    """``<method>_s<seed>``."""
    return f"{method}_s{seed}"


def unit_config(method: str, seed: int, presets: Sequence[str] = (), overrides: Sequence[str] = (),
                threads: int = 1, config: str | Path = DEFAULT_CONFIG) -> dict[str, Any]:
    """The TrainConfig (as a dict) of one unit: presets ``[*presets, method]`` (the method's preset last, so what
    defines the method wins over a scenario preset: mvtcae keeps no transition under ``sumo``'s LSTM prior), then
    ``overrides``, seed, threads."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    cfg = load_config(config, [*presets, method], [*overrides, f"seed={seed}", f"threads={threads}"])
    return cfg.to_dict()


def _config_diff(old: dict[str, Any], new: dict[str, Any], prefix: str = "") -> list[str]:
    out = []
    for key in sorted(set(old) | set(new)):
        if not prefix and key in IGNORED_CONFIG_KEYS:
            continue
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _config_diff(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key}: {a!r} -> {b!r}")
    return out


def run_unit(spec: dict[str, Any]) -> dict[str, Any]:
    """Train one unit (module-level so worker processes can run it). ``spec``: method, seed, data, out, config,
    train_config (dict), progress. Returns a summary row."""
    import torch

    from f2c_core.dataset import Trajectories
    from f2c_core.train import TrainConfig, train

    torch.set_num_threads(int(spec["train_config"].get("threads", 1)))
    cfg = TrainConfig.from_dict(json.loads(json.dumps(spec["train_config"])))
    traj = Trajectories.load(spec["data"])
    res = train(cfg, traj, spec["out"], progress=spec.get("progress", True))
    return {"unit": Path(spec["out"]).name, "method": spec["method"], "seed": spec["seed"],
            "best_val_loss": res["best_val_loss"], "steps": res["steps"], "seconds": round(res["seconds"], 3),
            "train_windows": res["train_windows"], "val_windows": res["val_windows"],
            "best_checkpoint": res["best_checkpoint"], "skipped": False}


def run_pretrain(run_dir: str | Path, methods: Sequence[str] = DEFAULT_METHODS, seeds: Sequence[int] = range(5),
                 presets: Sequence[str] = (), overrides: Sequence[str] = (), workers: int = 1, threads: int = 1,
                 data: str | Path | None = None, config: str | Path = DEFAULT_CONFIG, progress: bool = True,
                 log: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Pretrain methods x seeds (skipping finished units); ``workers`` > 1 trains units in parallel processes.
    Returns one row per unit and writes RUN/pretrain/summary.json."""
    from tqdm import tqdm

    run_dir = Path(run_dir)
    data = Path(data) if data is not None else run_dir / "data" / "trajectories.npz"
    if not data.exists():
        raise FileNotFoundError(f"no trajectory data {data}; run stage 1 first: python -m experiments.bipedal.collect "
                                f"--run-dir {run_dir}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    out_root = run_dir / "pretrain"
    out_root.mkdir(parents=True, exist_ok=True)
    rows: dict[str, dict[str, Any]] = {}
    todo: list[dict[str, Any]] = []
    for method in methods:
        for seed in seeds:
            name = unit_name(method, seed)
            out = out_root / name
            tcfg = unit_config(method, seed, presets, overrides, threads, config)
            metrics_path = out / "metrics.json"
            if metrics_path.exists():
                m = json.loads(metrics_path.read_text())
                diff = _config_diff(m.get("config", {}), json.loads(json.dumps(tcfg)))
                if diff:
                    raise SystemExit(f"error: {out} was trained with a different config ({'; '.join(diff)}); "
                                     "rerun with the original presets/overrides or use another --run-dir")
                log(f"[pretrain] {name}: done (metrics.json exists), skipping")
                rows[name] = {"unit": name, "method": method, "seed": seed, "best_val_loss": m["best_val_loss"],
                              "steps": m["steps"], "seconds": round(m["seconds"], 3),
                              "train_windows": m["train_windows"], "val_windows": m["val_windows"],
                              "best_checkpoint": m["best_checkpoint"], "skipped": True}
                continue
            if (out / "resume.pt").exists():
                log(f"[pretrain] {name}: unfinished (no metrics.json), continuing from its resume.pt")
            elif out.exists():
                log(f"[pretrain] {name}: unfinished (no metrics.json, no resume.pt), training it again from scratch")
            todo.append({"method": method, "seed": seed, "data": str(data), "out": str(out),
                         "train_config": tcfg, "progress": progress and workers == 1})
    t0 = time.perf_counter()
    if todo:
        log(f"[pretrain] training {len(todo)} unit(s) with {workers} worker(s): "
            + ", ".join(Path(s["out"]).name for s in todo))
    bar = tqdm(total=len(todo), desc="pretrain units", unit="unit", disable=not progress or len(todo) < 2,
               file=sys.stderr, dynamic_ncols=True)

    def done(name: str, row: dict[str, Any] | None) -> None:
        bar.update(1)
        if row is not None:
            rows[row["unit"]] = row
            log(f"[pretrain] {row['unit']}: {row['steps']} steps in {row['seconds']:.1f} s, "
                f"best val loss {row['best_val_loss']:.4f}")

    try:
        if workers == 1:
            for spec in todo:
                done(Path(spec["out"]).name, run_unit(spec))
        elif todo:
            run_units(run_unit, {Path(spec["out"]).name: spec for spec in todo}, workers, done, log, "pretrain")
    finally:
        bar.close()
    ordered = [rows[unit_name(m, s)] for m in methods for s in seeds]
    summary_path = out_root / "summary.json"
    old = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    units = {**old.get("units", {}), **{r["unit"]: r for r in ordered}}
    summary_path.write_text(json.dumps({"data": str(data), "units": units,
                                        "wall_s_last_invocation": round(time.perf_counter() - t0, 3)}, indent=1))
    log(f"[pretrain] {len(ordered)} unit(s) ready ({sum(not r['skipped'] for r in ordered)} trained now); "
        f"summary: {summary_path}")
    return ordered


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m experiments.bipedal.pretrain",
        description="Pipeline stage 2 (paper D.1 step 2): pretrain representation methods x seeds on "
                    "RUN/data/trajectories.npz with f2c_core.train into RUN/pretrain/<method>_s<seed>/best.pt. "
                    "Rerunning skips finished units (metrics.json present).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--run-dir", type=Path, required=True, help="run directory (reads RUN/data/trajectories.npz)")
    p.add_argument("--methods", nargs="+", choices=METHODS, default=list(DEFAULT_METHODS), help="methods (presets)")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4], help="seeds (paper: 0..4)")
    p.add_argument("--preset", action="append", default=[],
                   help="extra config/train.yaml preset(s) applied after the method's, e.g. fast or smoke")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="f2c_core.train override, e.g. --set epochs=10 --set model.latent_dim=24")
    p.add_argument("--workers", type=int, default=1, help="units trained in parallel processes")
    p.add_argument("--threads", type=int, default=1, help="torch threads per unit")
    p.add_argument("--data", type=Path, default=None, help="trajectories npz (default RUN/data/trajectories.npz)")
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="YAML of named training config blocks")
    p.add_argument("--no-progress", action="store_true", help="no tqdm progress bars")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        run_pretrain(args.run_dir, args.methods, args.seeds, args.preset, args.set, args.workers, args.threads,
                     args.data, args.config, progress=not args.no_progress)
    except (FileNotFoundError, ValueError, RuntimeError) as e:
        raise SystemExit(f"error: {e}") from None
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

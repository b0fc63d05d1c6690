"""Pretrain an MV-SSM (F2C, SLAC, MVTCAE) or CMC on trajectory data (paper D.1, step 2).

    python -m f2c_core.train --data DATA.npz --out runs/f2c_s0 --preset f2c --seed 0

Seeded and deterministic (same seed, same data, same thread count -> identical losses); a tqdm
progress bar; TensorBoard scalars ``losses/<term>`` (train) and ``val/<term>``; ``best.pt`` is the
checkpoint with the lowest validation loss, ``last.pt`` the final one, ``metrics.json`` the history.

Resumable: at every validation ``resume.pt`` holds the whole training state (parameters, Adam moments, the
step, the best loss and patience count, the history, every random generator and the position in the epoch's
shuffled order). A run started again in the same directory with the same config continues from it and ends
with the same parameters as an uninterrupted run (tested; work since the last validation is redone). It is
removed when the run finishes (``metrics.json`` written).
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import re
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from torch import nn
from tqdm import tqdm

from f2c_core.config_files import config_path

from .allocator import keep_freed_memory
from .checkpoint import build_model, save_checkpoint
from .dataset import SequenceDataset, Trajectories, normalization_stats, split_episodes
from .errors import ConfigError, DataError, require_paths, run_command
from .mvssm import ModelConfig, coerce_fields
from .objectives import Coefficients, MVSSMObjective

DEFAULT_CONFIG = config_path("train.yaml")


@dataclass
class TrainConfig:
    """Pretraining settings; every field is documented in config/train.yaml."""

    method: str = "f2c"
    """f2c (Eq. 10), slac (Eq. 7), mvtcae (Eq. 3) or cmc."""
    seed: int = 0
    """Seeds torch and numpy: same seed, same result."""
    epochs: int = 50
    """Passes over all training windows."""
    max_steps: int = 0
    """Cap on optimiser steps (0 = none)."""
    batch_size: int = 512
    """Windows per optimiser step."""
    seq_len: int = 8
    """H, steps per window."""
    lr: float = 3e-4
    """Adam learning rate."""
    grad_clip: float = 100.0
    """Max global gradient norm (0 = no clipping)."""
    val_fraction: float = 0.2
    """Fraction of episodes held out for validation."""
    view_dropout: float = 0.0
    """Probability that a view is hidden from the fusion at a training step (+Dropout variants)."""
    eval_every: int = 0
    """Optimiser steps between validations (0 = once per epoch)."""
    patience: int = 0
    """Stop after this many validations in a row without a new best validation loss (0 = run every epoch)."""
    log_every: int = 10
    """Optimiser steps between TensorBoard scalars."""
    threads: int = 1
    """torch intra-op threads."""
    cmc_temperature: float = 0.1
    """Softmax temperature of CMC's InfoNCE."""
    precision: str = "fp32"
    """fp32, or bf16 (view MLPs, decoders and critic in bfloat16; belief math fp32), or auto (bf16 on AMX CPUs)."""
    compile: bool = False
    """torch.compile the training loss (about 30 s once per run; faster iterations on long runs)."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """Architecture (f2c_core.mvssm.ModelConfig)."""

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ConfigError(f"unknown training config field(s): {sorted(unknown)}; known: {sorted(names)}")
        d = coerce_fields(cls, d)
        d["model"] = ModelConfig.from_dict(d.get("model", {}))
        return cls(**d)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def yaml_value(text: str) -> Any:
    """A ``--set key=value`` value parsed as YAML, except that a number in exponent notation without a dot
    (``6e-4``, which YAML 1.1 reads as a string) is a float."""
    value = yaml.safe_load(text)
    if isinstance(value, str) and re.fullmatch(r"[-+]?\d+(\.\d*)?[eE][-+]?\d+", value.strip()):
        return float(value)
    return value


def load_config(path: str | Path = DEFAULT_CONFIG, presets: Sequence[str] = (),
                overrides: Sequence[str] = ()) -> TrainConfig:
    """``defaults`` + named presets (in order) + ``key=value`` overrides (YAML values, dotted keys)."""
    with open(path) as f:
        blocks = yaml.safe_load(f)
    cfg = copy.deepcopy(blocks.get("defaults", {}))
    for name in presets:
        if name not in blocks:
            raise ConfigError(f"no preset {name!r} in {path}; "
                              f"available: {sorted(k for k in blocks if k != 'defaults')}")
        cfg = _merge(cfg, blocks[name])
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep:
            raise ConfigError(f"override {item!r} must look like key=value")
        node = cfg
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = yaml_value(value)
    try:
        return TrainConfig.from_dict(cfg)
    except (TypeError, ValueError) as e:  # a field of the wrong type (coerce_fields, ModelConfig)
        raise ConfigError(f"training config: {e}") from e


def make_objective(cfg: TrainConfig, model: nn.Module) -> nn.Module | None:
    if cfg.method == "cmc":
        return None
    return MVSSMObjective(Coefficients.for_method(cfg.method, model.n_views))


def compute_terms(model: nn.Module, objective: nn.Module | None, batch: dict, sample: bool = True
                  ) -> dict[str, torch.Tensor]:
    return model(batch) if objective is None else objective(model, batch, sample=sample)


def apply_view_dropout(batch: dict, p: float, gen: torch.Generator) -> dict:
    """Hide each present view from the fusion with probability p (targets keep the data mask)."""
    if p <= 0:
        return batch
    keep = (torch.rand(batch["mask"].shape, generator=gen) >= p).float()
    return {**batch, "mask": batch["mask"] * keep}


@torch.no_grad()
def evaluate_loss(model: nn.Module, objective: nn.Module | None, ds: SequenceDataset, batch_size: int
                  ) -> dict[str, float]:
    """Mean of every term over all validation windows, deterministic (belief means, no sampling)."""
    model.eval()
    sums: dict[str, float] = {}
    n = 0
    for batch in ds.iterate(batch_size):
        b = batch["prev_action"].shape[1]
        terms = compute_terms(model, objective, batch, sample=False)
        for k, v in terms.items():
            sums[k] = sums.get(k, 0.0) + float(v) * b
        n += b
    model.train()
    return {k: v / max(n, 1) for k, v in sums.items()}


def prepare(cfg: TrainConfig, traj: Trajectories) -> tuple[nn.Module, SequenceDataset, SequenceDataset]:
    if cfg.method == "mvtcae" and cfg.model.transition != "none":
        raise ConfigError("mvtcae (Eq. 3) has no transition: set model.transition=none (the mvtcae preset does)")
    train_eps, val_eps = split_episodes(traj, cfg.val_fraction, cfg.seed)
    train_traj = traj.select_episodes(train_eps)
    val_traj = traj.select_episodes(val_eps) if val_eps else train_traj
    train_ds = SequenceDataset(train_traj, cfg.seq_len)
    val_ds = SequenceDataset(val_traj, cfg.seq_len)
    if len(train_ds) == 0:
        raise DataError(f"no training window of {cfg.seq_len} steps: episodes are too short")
    torch.manual_seed(cfg.seed)
    model = build_model(cfg.method, traj.views, traj.action_dim, cfg.model, cfg.cmc_temperature)
    mean, std = normalization_stats(train_traj, traj.views, train_ds.d_max)
    if train_ds.d_max:
        model.set_normalization(mean, std)
    return model, train_ds, val_ds


def compile_loss(fn: Callable[..., Any], dynamic: bool | None = None) -> Callable[..., Any]:
    """``torch.compile`` for a training loss, with inductor's random ops falling back to ATen's.

    Inductor's own CPU ``randn`` (the reparameterisation noise of ``MVSSM.filter``, H x B x D normals) took
    4.8 ms of a 46 ms F2C iteration here, ATen's takes about 0.2 ms (bench/README.md); and with ATen's
    generator the compiled loss draws the same noise as eager under the same seed (tested).
    """
    return torch.compile(fn, dynamic=dynamic, options={"fallback_random": True})


def train(cfg: TrainConfig, traj: Trajectories, out_dir: str | Path, progress: bool = True,
          tensorboard: bool = True, resume: bool = True) -> dict[str, Any]:
    """Train, validate, checkpoint. Returns the history and the best validation loss. With ``resume``, a
    ``resume.pt`` left in ``out_dir`` by an interrupted run of the same config is continued (a different config
    raises :class:`ConfigError`)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads)
    keep_freed_memory()                  # no page faults on each iteration's big buffers (f2c_core/allocator.py)
    model, train_ds, val_ds = prepare(cfg, traj)
    objective = make_objective(cfg, model)
    if hasattr(model, "set_precision"):
        model.set_precision(cfg.precision)
    loss_fn = lambda batch: compute_terms(model, objective, batch)  # noqa: E731
    if cfg.compile:
        loss_fn = compile_loss(loss_fn)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, fused=True)
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    torch.manual_seed(cfg.seed)
    writer = None
    if tensorboard:
        from torch.utils.tensorboard import SummaryWriter
        writer = SummaryWriter(str(out / "tb"))
    B = min(cfg.batch_size, len(train_ds))
    steps_per_epoch = len(train_ds) // B
    total = cfg.epochs * steps_per_epoch
    if cfg.max_steps:
        total = min(total, cfg.max_steps)
    eval_every = cfg.eval_every or steps_per_epoch
    history: dict[str, list] = {"step": [], "train_loss": [], "val": []}
    best = math.inf
    since_best = 0                       # validations since the last new best
    step = 0
    t0 = time.perf_counter()
    cfg_dict = cfg.to_dict()
    resume_path = out / "resume.pt"
    epoch_rng = copy.deepcopy(rng.bit_generator.state)   # the generator's state before this epoch's shuffle
    in_epoch = skip = 0                                  # batches taken in this epoch; to skip on resuming
    elapsed_before = 0.0
    if resume and resume_path.exists():
        state = torch.load(resume_path, weights_only=False)
        if state["config"] != cfg_dict:
            raise ConfigError(f"{resume_path} belongs to a run with another config; use another --out or delete it")
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        step, best, since_best, total = state["step"], state["best"], state["since_best"], state["total"]
        history, elapsed_before = state["history"], state["elapsed_s"]
        rng.bit_generator.state = epoch_rng = state["epoch_rng"]
        skip = state["in_epoch"]
        gen.set_state(state["dropout_generator"])
        torch.set_rng_state(state["torch_rng"])
        print(f"[train] {cfg.method} seed {cfg.seed}: resuming at step {step} of {total} from {resume_path}",
              file=sys.stderr, flush=True)

    def save_resume() -> None:
        state = {"config": cfg_dict, "model": model.state_dict(), "optimizer": opt.state_dict(), "step": step,
                 "best": best, "since_best": since_best, "total": total, "history": history,
                 "elapsed_s": elapsed_before + time.perf_counter() - t0, "epoch_rng": epoch_rng,
                 "in_epoch": in_epoch, "dropout_generator": gen.get_state(), "torch_rng": torch.get_rng_state()}
        tmp = resume_path.with_suffix(".tmp")
        torch.save(state, tmp)
        tmp.replace(resume_path)                         # atomic: a kill mid-save keeps the previous state

    def validate() -> float:
        nonlocal best, since_best
        val = evaluate_loss(model, objective, val_ds, max(B, 256))
        history["val"].append({"step": step, **val})
        if writer:
            for k, v in val.items():
                writer.add_scalar(f"val/{k}", v, step)
        since_best += 1
        if val["loss"] < best:
            best, since_best = val["loss"], 0
            save_checkpoint(out / "best.pt", model, cfg.method, cfg_dict, {"step": step, "val": val})
        return val["loss"]

    bar = tqdm(total=total, initial=step, desc=f"{cfg.method} seed {cfg.seed}", disable=not progress, unit="it",
               dynamic_ncols=True, file=sys.stderr)
    model.train()
    while step < total:
        epoch_rng = copy.deepcopy(rng.bit_generator.state)
        in_epoch, skip = skip, 0
        for batch in train_ds.iterate(B, rng, drop_last=True, skip_batches=in_epoch):
            in_epoch += 1
            batch = apply_view_dropout(batch, cfg.view_dropout, gen)
            terms = loss_fn(batch)
            opt.zero_grad(set_to_none=True)
            terms["loss"].backward()
            if cfg.grad_clip:
                torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
            opt.step()
            step += 1
            loss = terms["loss"].item()
            if not math.isfinite(loss):
                raise FloatingPointError(f"non-finite loss at step {step}: { {k: v.item() for k, v in terms.items()} }")
            history["step"].append(step)
            history["train_loss"].append(loss)
            if writer and step % cfg.log_every == 0:
                for k, v in terms.items():
                    writer.add_scalar(f"losses/{k}", v.item(), step)
            bar.update(1)
            if step % eval_every == 0 or step == total:
                vl = validate()
                bar.set_postfix(loss=f"{loss:.3f}", val=f"{vl:.3f}", best=f"{best:.3f}")
                if cfg.patience and since_best >= cfg.patience:
                    total = step             # validation stopped improving
                if step < total:
                    save_resume()
            if step >= total:
                break
    bar.close()
    if not history["val"] or history["val"][-1]["step"] != step:
        validate()
    save_checkpoint(out / "last.pt", model, cfg.method, cfg_dict, {"step": step, "val": history["val"][-1]})
    if writer:
        writer.close()
    result = {"best_val_loss": best, "steps": step, "stopped_early": bool(cfg.patience and since_best >= cfg.patience),
              "seconds": elapsed_before + time.perf_counter() - t0, "resumed": elapsed_before > 0,
              "train_windows": len(train_ds), "val_windows": len(val_ds), "history": history,
              "config": cfg_dict, "best_checkpoint": str(out / "best.pt")}
    with open(out / "metrics.json", "w") as f:
        json.dump(result, f, indent=1)
    resume_path.unlink(missing_ok=True)
    return result


def load_data(paths: Sequence[str | Path], views_yaml: str | Path | None = None) -> Trajectories:
    """Trajectories from ``.npz`` files, concatenated. (rosbag2 directories: ``f2c train`` from the
    f2c_ros command line, which passes :func:`f2c_ros.bags.bag_dataset.load_data` as the loader.)
    A missing, unreadable or non-.npz file raises :class:`f2c_core.errors.DataError`."""
    parts = []
    for p in paths:
        p = Path(p)
        if not p.exists():
            raise DataError(f"{p}: no such file or directory")
        if p.suffix != ".npz" or not p.is_file():
            raise DataError(f"{p}: expected a .npz trajectory file (bags: use the `f2c` command)")
        try:
            parts.append(Trajectories.load(p))
        except Exception as e:  # np.load / a missing key: BadZipFile, ValueError, KeyError, OSError, ...
            raise DataError(f"{p}: not a readable trajectory file ({type(e).__name__}: {e})") from e
    return Trajectories.concatenate(parts)


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    p = parser or argparse.ArgumentParser(prog="f2c train", description=__doc__,
                                          formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", nargs="+", required=True,
                   help="trajectory .npz file(s); with the f2c command also rosbag2 directories")
    p.add_argument("--views", help="scenario YAML for bags (default config/bipedal_ros.yaml)")
    p.add_argument("--out", required=True, help="run directory (checkpoints, metrics.json, tb/)")
    p.add_argument("--config", default=str(DEFAULT_CONFIG), help="YAML of named config blocks")
    p.add_argument("--preset", action="append", default=[], help="config block(s) to apply, in order")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a field, e.g. --set lr=1e-3 --set model.latent_dim=32")
    p.add_argument("--seed", type=int, help="shortcut for --set seed=N")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return p


def main(argv: Sequence[str] | None = None, args: argparse.Namespace | None = None, loader=None) -> int:
    """``loader(paths, views_yaml) -> Trajectories`` replaces :func:`load_data` (the ROS CLI adds bags).
    Given ``args`` (parsed by the ``f2c`` command, which reports user errors itself) bad input raises
    :class:`f2c_core.errors.UserError`; given ``argv``, it is one stderr line and exit status 2."""
    if args is None:
        parser = build_parser()
        return run_command(parser, main, None, parser.parse_args(argv), loader)
    require_paths("--data", args.data)
    require_paths("--views", [args.views])
    require_paths("--config", [args.config])
    overrides = list(args.set) + ([f"seed={args.seed}"] if args.seed is not None else [])
    cfg = load_config(args.config, args.preset, overrides)
    traj = (loader or load_data)(args.data, args.views)
    print(f"[f2c train] {cfg.method}: {len(traj.episodes())} episodes, {len(traj)} steps, views "
          f"{[v.name for v in traj.views]}, action dim {traj.action_dim}", file=sys.stderr)
    res = train(cfg, traj, args.out, progress=not args.no_progress)
    last = res["history"]["val"][-1]
    print(f"[f2c train] {res['steps']} steps in {res['seconds']:.1f} s; best val loss {res['best_val_loss']:.4f}; "
          f"last val terms: " + ", ".join(f"{k}={v:.3f}" for k, v in last.items() if "/" not in k and k != "step"))
    print(f"[f2c train] best checkpoint: {res['best_checkpoint']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

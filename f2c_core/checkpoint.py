"""Checkpoints: a state dict plus the view spec and configs, loadable with ``weights_only=True``.

A checkpoint holds only tensors and plain containers (no pickled code), so loading never executes
anything from the file. ``load_model`` rebuilds the model and, given the views of the data or scenario
it is about to see, fails with a message naming every mismatch.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch
from torch import nn

from .cmc import CMC
from .errors import UserError
from .mvssm import MVSSM, ModelConfig
from .views import ViewSpec, check_compatible, parse_views

FORMAT = "f2c-checkpoint/1"


class CheckpointError(UserError, ValueError):
    """A checkpoint file that cannot be read, is not an F2C checkpoint, or is inconsistent."""


class CheckpointNotFoundError(CheckpointError, FileNotFoundError):
    """The checkpoint path does not exist."""


def build_model(method: str, views: Sequence[ViewSpec], action_dim: int, model_cfg: ModelConfig,
                cmc_temperature: float = 0.1) -> nn.Module:
    if method == "cmc":
        return CMC(views, action_dim, model_cfg, temperature=cmc_temperature)
    if method in ("f2c", "slac", "mvtcae"):
        return MVSSM(views, action_dim, model_cfg)
    raise ValueError(f"unknown method {method!r}; choose f2c, slac, mvtcae or cmc")


def save_checkpoint(path: str | Path, model: nn.Module, method: str, train_config: dict[str, Any],
                    metrics: dict[str, Any] | None = None) -> None:
    payload = {
        "format": FORMAT,
        "method": method,
        "views": [v.to_dict() for v in model.views],
        "action_dim": int(model.action_dim),
        "model_config": asdict(model.cfg),
        "train_config": train_config,
        "cmc_temperature": float(getattr(model, "temperature", 0.1)),
        "metrics": metrics or {},
        "state_dict": model.state_dict(),
    }
    tmp = Path(str(path) + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The checkpoint dict; :class:`CheckpointError` when the file is missing, unreadable or not ours."""
    if not Path(path).is_file():
        raise CheckpointNotFoundError(f"checkpoint not found: {path}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch.load fails with many types (UnpicklingError, RuntimeError, EOFError, ...)
        raise CheckpointError(f"{path}: not a readable checkpoint, the file is corrupt or truncated "
                              f"({type(e).__name__})") from e
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not an F2C checkpoint (expected format {FORMAT!r})")
    return ckpt


def load_model(path: str | Path, expected_views: Sequence[ViewSpec] | None = None,
               what: str = "data") -> tuple[nn.Module, dict[str, Any]]:
    """Rebuild the model of a checkpoint (in eval mode) -> (model, checkpoint dict)."""
    ckpt = read_checkpoint(path)
    views = parse_views(ckpt.get("views", []))
    if expected_views is not None:
        check_compatible(views, expected_views, what)
    try:
        model = build_model(ckpt["method"], views, ckpt["action_dim"], ModelConfig.from_dict(ckpt["model_config"]),
                            ckpt.get("cmc_temperature", 0.1))
        model.load_state_dict(ckpt["state_dict"])
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        raise CheckpointError(f"{path}: inconsistent checkpoint ({type(e).__name__}: {e})") from e
    model.eval()
    return model, ckpt

"""The BipedalWalker protocol's configuration (``config/bipedal_protocol.yaml``): ``defaults`` merged with a
protocol block (``full``, ``reduced``, ``smoke``) and ``--set section.key=value`` overrides. Every stage command
(collect, pretrain, policy, evaluate) and the whole-protocol command (``experiments.bipedal.protocol``) read
their settings through :func:`load_protocol`; this module imports none of them.
"""
from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent.parent
DEFAULT_PROTOCOL_CONFIG = ROOT / "config" / "bipedal_protocol.yaml"
"""The repository's protocol YAML."""


def repo_path(path: str | Path) -> str:
    """A relative path that does not exist from the working directory is taken relative to the repository root
    (so ``views: config/bipedal.yaml`` works from anywhere)."""
    p = Path(path)
    if not p.is_absolute() and not p.exists() and (ROOT / p).exists():
        return str(ROOT / p)
    return str(p)


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), Mapping) else copy.deepcopy(v)
    return out


def parse_set(item: str) -> tuple[list[str], Any]:
    """``section.key=value`` -> (["section", "key"], YAML-parsed value; a number in exponent notation without a
    dot, such as ``6e-4``, which YAML 1.1 reads as a string, is a float)."""
    key, sep, value = item.partition("=")
    if not sep or not key:
        raise ValueError(f"override {item!r} must look like section.key=value")
    from f2c_core.train import yaml_value

    return key.split("."), yaml_value(value)


def load_protocol(path: str | Path = DEFAULT_PROTOCOL_CONFIG, name: str | None = None,
                  sets: Sequence[tuple[list[str], Any]] = ()) -> dict[str, Any]:
    """``defaults`` merged with the block ``name`` (None: defaults only) and the ``sets`` overrides."""
    with open(path) as f:
        blocks = yaml.safe_load(f)
    if not isinstance(blocks, dict) or "defaults" not in blocks:
        raise ValueError(f"{path}: expected a mapping with a `defaults` block")
    cfg = copy.deepcopy(blocks["defaults"])
    if name is not None:
        if name not in blocks or name == "defaults":
            raise ValueError(f"no protocol {name!r} in {path}; available: "
                             f"{sorted(k for k in blocks if k != 'defaults')}")
        cfg = _merge(cfg, blocks[name])
    for keys, value in sets:
        node = cfg
        for k in keys[:-1]:
            if not isinstance(node.get(k), dict):
                node[k] = {}
            node = node[k]
        node[keys[-1]] = value
    for section in ("collect", "pretrain", "policy", "evaluate"):
        if not isinstance(cfg.get(section, {}), dict):
            raise ValueError(f"{path}: section {section!r} must be a mapping")
    return cfg

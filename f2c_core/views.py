"""View specifications: what each sensor view of the MV-POMDP (paper section 3) looks like.

A scenario YAML lists its views; each entry becomes a :class:`ViewSpec`::

    views:
      - {name: angles, size: 5, kind: real}
      - {name: contacts, size: 2, kind: binary, normalize: false}
      - {name: cam0, shape: [3, 84, 84], kind: image}

Fields:
  name       unique view name (used for topics, checkpoints, error messages)
  size       number of floats of a vector view (``real`` or ``binary``)
  shape      [C, H, W] of an ``image`` view (uint8 in [0, 255] or float in [0, 1])
  kind       ``real`` (Gaussian decoder), ``binary`` (Bernoulli decoder), ``image`` (conv decoder)
  normalize  standardise a real view with train-set mean/std (default true for real, false otherwise)
  indices    optional: which entries of a flat source observation form this view (used by wrappers)
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import UserError

KINDS = ("real", "binary", "image")


class ViewSpecError(UserError, ValueError):
    """A view spec is malformed, or two view specs disagree (checkpoint vs data)."""


@dataclass(frozen=True)
class ViewSpec:
    name: str
    kind: str = "real"
    size: int = 0
    shape: tuple[int, ...] = ()
    normalize: bool | None = None
    indices: tuple[int, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        if not self.name or not isinstance(self.name, str):
            raise ViewSpecError(f"view name must be a non-empty string, got {self.name!r}")
        if self.kind not in KINDS:
            raise ViewSpecError(f"view {self.name!r}: kind must be one of {KINDS}, got {self.kind!r}")
        if self.kind == "image":
            if len(self.shape) != 3 or min(self.shape) <= 0:
                raise ViewSpecError(f"image view {self.name!r} needs shape [C, H, W], got {list(self.shape)}")
            object.__setattr__(self, "size", int(self.shape[0] * self.shape[1] * self.shape[2]))
        else:
            size = self.size or len(self.indices)
            if size <= 0:
                raise ViewSpecError(f"vector view {self.name!r} needs a positive size")
            if self.indices and len(self.indices) != size:
                raise ViewSpecError(
                    f"view {self.name!r}: size {size} but {len(self.indices)} indices {list(self.indices)}")
            object.__setattr__(self, "size", int(size))
            object.__setattr__(self, "shape", (int(size),))
        if self.normalize is None:
            object.__setattr__(self, "normalize", self.kind == "real")

    @property
    def is_vector(self) -> bool:
        return self.kind != "image"

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name, "kind": self.kind, "normalize": bool(self.normalize)}
        if self.kind == "image":
            d["shape"] = list(self.shape)
        else:
            d["size"] = self.size
        if self.indices:
            d["indices"] = list(self.indices)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ViewSpec:
        unknown = set(d) - {"name", "kind", "size", "shape", "normalize", "indices"}
        if unknown:
            raise ViewSpecError(f"view {d.get('name')!r}: unknown field(s) {sorted(unknown)}")
        return cls(
            name=d["name"],
            kind=d.get("kind", "real"),
            size=int(d.get("size", 0) or 0),
            shape=tuple(int(x) for x in d.get("shape", ()) or ()),
            normalize=d.get("normalize"),
            indices=tuple(int(i) for i in d.get("indices", ()) or ()),
        )


def parse_views(entries: Iterable[dict[str, Any]]) -> list[ViewSpec]:
    views = [ViewSpec.from_dict(e) for e in entries]
    if not views:
        raise ViewSpecError("at least one view is needed")
    names = [v.name for v in views]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ViewSpecError(f"duplicate view names: {sorted(dup)}")
    return views


@dataclass(frozen=True)
class ViewsFile:
    """A views YAML (``config/bipedal.yaml``): the simulator it describes and its views. The one typed reader of
    that file (:func:`load_views_file`); the simulator bridges, the ROS scenario and the trainer all use it."""

    env_id: str
    """``env``: the simulator id (e.g. ``BipedalWalker-v3``)."""
    action_dim: int
    """``action_dim``: size of the action as the model sees a_{t-1} (a multi-discrete action's one-hots)."""
    max_episode_steps: int | None
    """``max_episode_steps``: the step limit (None: the simulator's own)."""
    views: list[ViewSpec]
    """``views``: the view specs, in the model's order."""
    action_nvec: tuple[int, ...] | None = None
    """``action_nvec``: categories per component of a multi-discrete action (None: continuous,
    ``action_dim`` floats); ``action_dim`` must then be their sum (:mod:`f2c_core.actions`)."""

    def action_encoding(self) -> Any:
        """The :class:`f2c_core.actions.ActionEncoding` of this scenario's action."""
        from .actions import ActionEncoding

        return ActionEncoding(nvec=self.action_nvec) if self.action_nvec else ActionEncoding(self.action_dim)


def load_views_file(path: str | Path) -> ViewsFile:
    """Read a views YAML: a mapping with ``views:`` (and ``env``, ``action_dim``, ``max_episode_steps``), or a bare
    list of views (then the BipedalWalker defaults). Raises :class:`ViewSpecError` naming the file."""
    with open(path) as f:
        doc = yaml.safe_load(f)
    if isinstance(doc, list):
        doc = {"views": doc}
    if not isinstance(doc, dict) or "views" not in doc:
        raise ViewSpecError(f"{path}: expected a mapping with `env`, `action_dim` and `views` (or a list of views)")
    try:
        steps = doc.get("max_episode_steps")
        nvec = doc.get("action_nvec")
        nvec = tuple(int(n) for n in nvec) if nvec else None
        action_dim = int(doc.get("action_dim", sum(nvec) if nvec else 4))
        if nvec and action_dim != sum(nvec):
            raise ValueError(f"action_dim {action_dim} must be the one-hot size sum(action_nvec) = {sum(nvec)}")
        return ViewsFile(env_id=str(doc.get("env", "BipedalWalker-v3")), action_dim=action_dim,
                         max_episode_steps=int(steps) if steps else None, views=parse_views(doc["views"]),
                         action_nvec=nvec)
    except (TypeError, ValueError) as e:
        raise ViewSpecError(f"{path}: {e}") from None


def load_views(path: str | Path) -> list[ViewSpec]:
    """The views of a views YAML (:func:`load_views_file`)."""
    return load_views_file(path).views


def check_compatible(expected: Sequence[ViewSpec], found: Sequence[ViewSpec], what: str = "data") -> None:
    """Fail with a message naming every difference between a model's views and ``found``."""
    problems: list[str] = []
    exp = {v.name: v for v in expected}
    got = {v.name: v for v in found}
    for name in exp.keys() - got.keys():
        problems.append(f"view {name!r} is in the model but missing from the {what}")
    for name in got.keys() - exp.keys():
        problems.append(f"view {name!r} is in the {what} but unknown to the model")
    for name in exp.keys() & got.keys():
        e, g = exp[name], got[name]
        if e.kind != g.kind:
            problems.append(f"view {name!r}: model kind {e.kind!r}, {what} kind {g.kind!r}")
        if e.shape != g.shape:
            problems.append(f"view {name!r}: model shape {list(e.shape)}, {what} shape {list(g.shape)}")
    if not problems and [v.name for v in expected] != [v.name for v in found]:
        problems.append(f"view order differs: model {[v.name for v in expected]}, "
                        f"{what} {[v.name for v in found]}")
    if problems:
        raise ViewSpecError("views do not match the model: " + "; ".join(sorted(problems)))

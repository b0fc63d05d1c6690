"""BipedalWalker-v3 as a multi-view POMDP (paper section 5.1, appendix D.1): the Bipedal defaults of
:mod:`sim_bridges.multiview`.

The flat 24-float BipedalWalker observation is split into the paper's 5 views (``config/bipedal.yaml``); the
wrappers (multi-view, missing views, mean imputation, belief) are the scenario-agnostic ones of
:mod:`sim_bridges.multiview`, re-exported here for the Bipedal pipeline.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym

from f2c_core.config_files import config_path
from f2c_core.missing import MissingPattern
from sim_bridges.multiview import (
    BeliefObservation,
    CMCObservation,
    MaskStream,
    MeanImputationFlatten,
    MissingViews,
    MultiViewObservation,
    ScenarioFile,
    check_fill,
    draw_masks,
    episode_mask,
    load_fill,
    make_multiview_env,
    split_views,
    view_means,
    view_spaces,
)
from sim_bridges.multiview import load_scenario as _load_scenario

__all__ = [
    "DEFAULT_SCENARIO",
    "BipedalScenario",
    "BeliefObservation",
    "CMCObservation",
    "MaskStream",
    "MeanImputationFlatten",
    "MissingViews",
    "MultiViewObservation",
    "draw_masks",
    "episode_mask",
    "load_fill",
    "load_scenario",
    "make_bipedal_env",
    "check_fill",
    "split_views",
    "view_means",
    "view_spaces",
]

DEFAULT_SCENARIO = config_path("bipedal.yaml")
"""The repository's BipedalWalker-v3 scenario (the paper's 5 views)."""

BipedalScenario = ScenarioFile
"""A scenario YAML (``config/bipedal.yaml``): simulator id, action size, step limit and the views."""


def load_scenario(path: str | Path = DEFAULT_SCENARIO) -> BipedalScenario:
    """:func:`sim_bridges.multiview.load_scenario`, by default of ``config/bipedal.yaml``."""
    return _load_scenario(path)


def make_bipedal_env(views_yaml: str | Path = DEFAULT_SCENARIO, pattern: str | MissingPattern = "none",
                     seed: int | None = 0, representation: str | Path | None = None,
                     fill: Mapping[str, Any] | str | Path | None = None, *, use_variance: bool = False,
                     max_episode_steps: int | None = None, render_mode: str | None = None) -> gym.Env:
    """:func:`sim_bridges.multiview.make_multiview_env`, by default of ``config/bipedal.yaml``."""
    return make_multiview_env(views_yaml, pattern, seed, representation, fill, use_variance=use_variance,
                              max_episode_steps=max_episode_steps, render_mode=render_mode)

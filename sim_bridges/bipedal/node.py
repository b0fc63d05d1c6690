"""``f2c-sim``: the simulator node with the BipedalWalker scenario as its default
(``python -m sim_bridges.bipedal.node``).

The node is the scenario-agnostic :mod:`sim_bridges.sim_node` (the module docstring there lists what it publishes
at every tick and how lockstep and free modes step); this module gives it ``config/bipedal_ros.yaml``
(BipedalWalker-v3 at 50 Hz, the action ``effort`` = hip1 knee1 hip2 knee2 in [-1, 1]) when no ``scenario``
parameter is given. ``f2c-sim --ros-args -p scenario:=config/sumo_ros.yaml`` runs another scenario's simulator.

:class:`BipedalSim` is :class:`sim_bridges.gym_sim.GymSim` with BipedalWalker's defaults; :class:`SimDriver`,
:class:`SimTick`, :func:`tick_messages` and :func:`parameter_table` are re-exported from the generic modules.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from f2c_ros.scenario import DEFAULT_SCENARIO
from sim_bridges.gym_sim import GymSim, SimDriver, SimTick, tick_messages
from sim_bridges.sim_node import SimNode, parameter_table
from sim_bridges.sim_node import main as sim_main

__all__ = ["BipedalSim", "BipedalSimNode", "SimDriver", "SimTick", "main", "parameter_table", "tick_messages"]

BipedalSimNode = SimNode
"""The simulator node (:class:`sim_bridges.sim_node.SimNode`; the Bipedal scenario is its default)."""


class BipedalSim(GymSim):
    """:class:`~sim_bridges.gym_sim.GymSim` of BipedalWalker-v3: 50 ticks per sim second, 4 torques in [-1, 1]."""

    def __init__(self, env_id: str = "BipedalWalker-v3", tick_hz: float = 50.0, seed: int = 0, episodes: int = 0,
                 max_episode_steps: int = 1600, action_dim: int = 4) -> None:
        super().__init__(env_id, tick_hz, seed, episodes, max_episode_steps, action_dim)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``f2c-sim``; returns the exit status (0 after the episodes or on SIGINT/SIGTERM)."""
    return sim_main(argv, "f2c-sim", DEFAULT_SCENARIO, "BipedalWalker-v3 by default, any scenario's gymnasium "
                    "simulator with -p scenario:=")


if __name__ == "__main__":
    sys.exit(main())

"""``f2c-sim-sumo``: the simulator node with the SUMO 2x2 grid scenario as its default
(``python -m sim_bridges.sumo.node``).

The node is :mod:`sim_bridges.sim_node` (what it publishes at every tick, lockstep and free modes) running
``config/sumo_ros.yaml``: SUMO-RL's 2x2 grid through libsumo (:mod:`sim_bridges.sumo.env`; one simulation per
process, so this process owns it), one tick = one env step = 5 simulated seconds (``tick_hz: 0.2``), the
observation = the 4 junctions' 84 numbers, the action = the next green phase of each junction: a
``sensor_msgs/JointState`` with ``name`` = the junction ids 1 2 5 6 and ``effort`` = the phase index 0-3 as a
float. A phase that is not an integer in [0, 4) is rejected and counted (it answers no tick).

Before the simulator starts, :func:`check_scenario` refuses a scenario whose action names are not the grid's
junction ids (in the env's order) or whose simulator is not the grid.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from f2c_core.config_files import config_path
from f2c_ros.scenario import Scenario, ScenarioError
from sim_bridges.sim_node import main as sim_main

__all__ = ["DEFAULT_SCENARIO", "check_scenario", "main"]

DEFAULT_SCENARIO = config_path("sumo_ros.yaml")
"""The repository's SUMO ROS scenario."""


def check_scenario(scen: Scenario) -> None:
    """Raise :class:`ScenarioError` unless ``scen`` runs the SUMO grid with the junction ids as action names."""
    from sim_bridges.sumo.env import ENV_ID, JUNCTIONS

    if scen.sim.env_id.rpartition(":")[2] != ENV_ID:
        raise ScenarioError(f"{scen.path}: its simulator is {scen.sim.env_id!r}, not the SUMO grid {ENV_ID!r} "
                            "(run that scenario with f2c-sim)")
    if scen.action.names != JUNCTIONS:
        raise ScenarioError(f"{scen.path}: action.names must be the junction ids {list(JUNCTIONS)} in this order "
                            f"(the env's action components), got {list(scen.action.names)}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``f2c-sim-sumo``; returns the exit status (0 after the episodes or on SIGINT/SIGTERM)."""
    return sim_main(argv, "f2c-sim-sumo", DEFAULT_SCENARIO, "SUMO-RL's 2x2 traffic grid through libsumo",
                    check_scenario)


if __name__ == "__main__":
    sys.exit(main())

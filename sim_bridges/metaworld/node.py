"""``f2c-sim-metaworld``: the simulator node with the Metaworld cameras scenario as its default
(``python -m sim_bridges.metaworld.node --ros-args -p task:=drawer-close-v3``).

The node is :mod:`sim_bridges.sim_node` (what it publishes at every tick, lockstep and free modes) running
``config/metaworld_ros.yaml``: one Metaworld v3 task (:mod:`sim_bridges.metaworld.env`, ``F2C/MetaworldCameras-v0``;
the ROS parameter ``task``, a v3 env name or one of the paper's task keys, default ``drawer-close-v3``) rendered
offscreen by MuJoCo on the CPU, one tick = one env step = 1 / 80 s of sim time (Metaworld's ``frame_skip`` 5 x
MuJoCo's 2.5 ms timestep). The observation is a Dict: each camera's frame goes out as ``sensor_msgs/Image`` (rgb8,
84 x 84, stamped with the tick, frame_id = the view) on its ground-truth topic ``topics.camera/<view>``, which that
camera's sensor reads; the flat observation topic carries the rest, the gripper opening (1 float). The action is
Metaworld's ``Box(-1, 1, (4,))``: a ``sensor_msgs/JointState`` with ``name`` = the scenario's ``action.names`` and
``effort`` = hand displacement x, y, z and the gripper effort.

Before the simulator starts, :func:`check_scenario` refuses a scenario whose simulator is not the Metaworld cameras
env or that has a view which is no image view.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from f2c_core.config_files import config_path
from f2c_ros.scenario import Scenario, ScenarioError
from sim_bridges.sim_node import main as sim_main

__all__ = ["DEFAULT_SCENARIO", "DEFAULT_TASK", "ENV_PARAMETERS", "check_scenario", "main"]

DEFAULT_SCENARIO = config_path("metaworld_ros.yaml")
"""The repository's Metaworld ROS scenario."""
DEFAULT_TASK = "drawer-close-v3"
ENV_PARAMETERS = [("task", DEFAULT_TASK, "the Metaworld v3 task (a v3 env name such as hammer-v3, or one of the "
                                         "paper's tasks: close_drawer, open_door, push_wall, pick_place, "
                                         "peg_unplug, close_box, hammer, open_window)")]
"""The simulator's own ROS parameters, passed to ``MetaworldCamerasEnv`` (``gym.make`` keywords)."""


def check_scenario(scen: Scenario) -> None:
    """Raise :class:`ScenarioError` unless ``scen`` runs the Metaworld cameras env with image views only."""
    from sim_bridges.metaworld.env import ENV_ID  # (sets MUJOCO_GL before mujoco is imported)

    if scen.sim.env_id.rpartition(":")[2] != ENV_ID:
        raise ScenarioError(f"{scen.path}: its simulator is {scen.sim.env_id!r}, not the Metaworld cameras env "
                            f"{ENV_ID!r} (run that scenario with f2c-sim)")
    vector = [v.name for v in scen.views if v.kind != "image"]
    if vector:
        raise ScenarioError(f"{scen.path}: views {vector} are not camera images; the Metaworld cameras env has image "
                            "views only (its gripper state is no view)")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``f2c-sim-metaworld``; returns the exit status (0 after the episodes or on SIGINT/SIGTERM)."""
    return sim_main(argv, "f2c-sim-metaworld", DEFAULT_SCENARIO, "a Metaworld v3 task seen by three cameras, "
                    "MuJoCo offscreen", check_scenario, ENV_PARAMETERS)


if __name__ == "__main__":
    sys.exit(main())

"""The SUMO 2x2 traffic grid as a multi-view POMDP (paper section 5.2, appendix D.2, E.2).

The scene is SUMO-RL's ``nets/2x2grid`` (the interface the paper used): 4 signalised junctions (ids 1, 2, 5,
6), each with 8 incoming lanes (4 horizontal, 4 vertical), and SUMO-RL's route file: 4 flows, one from each
entering road end, spawning a vehicle with probability 0.1 per second (``departLane="best"``), drawn by SUMO's
RNG with the episode's seed. SUMO runs in-process through libsumo (``LIBSUMO_AS_TRACI=1``; libsumo holds ONE
simulation per process, so vectorised copies must be subprocesses).

Observation (``Box(0, 1, (84,))``): the 4 junctions' 21 numbers, junction by junction (1, 2, 5, 6); each
junction is one view of ``config/sumo.yaml`` (paper 5.2 "multi-view observations"):

====  ==========================================================================================
 0-3  the current green phase, one-hot (SUMO-RL's green phase index; a yellow transition counts as
      the phase it leads to)
   4  the duration of the current phase, ``min(1, seconds since the last phase change / max_green)``
      (the yellow seconds included; ``max_green`` = 50 s)
5-12  density of all vehicles per incoming lane: vehicles / (lane length / (2.5 m + mean vehicle
      length)), clipped to 1 (SUMO-RL ``get_lanes_density``)
13-20 density of stopped vehicles per incoming lane (halting, speed < 0.1 m/s), same normalisation
      (SUMO-RL ``get_lanes_queue``)
====  ==========================================================================================

Action (``MultiDiscrete([4, 4, 4, 4])``): the next green phase of each junction. One agent sets all four
every ``delta_time`` = 5 s; a change goes through ``yellow_time`` = 2 s of yellow, and a phase younger than
``yellow_time + min_green`` = 7 s is kept (SUMO-RL's rules). One env step = 5 simulated seconds.

Reward (paper D.2): ``min_j 1 / W_j``, where ``W_j`` is the waiting time in junction j: the summed
accumulated waiting time (SUMO ``vehicle.getAccumulatedWaitingTime``, memory 1000 s) of the vehicles on
its incoming lanes, in seconds. The division is guarded: ``W_j`` is floored at ``WAIT_FLOOR_S`` = 1 s, so a
junction with no waiting vehicle gives 1 (the largest value) and the reward lies in (0, 1].

Episodes last ``num_seconds`` = 3600 simulated seconds (720 steps) and end truncated; nothing terminates.
``reset(seed=s)`` runs SUMO with ``--seed s``; a reset without a seed draws the next SUMO seed from the
env's generator (so ``reset(seed=s)`` then plain resets is one reproducible stream).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

os.environ.setdefault("LIBSUMO_AS_TRACI", "1")   # before sumo_rl reads it (at import): libsumo, in-process


def _set_sumo_home() -> None:
    if "SUMO_HOME" not in os.environ:
        import sumo  # the eclipse-sumo wheel

        os.environ["SUMO_HOME"] = sumo.SUMO_HOME


_set_sumo_home()

import sumo_rl  # noqa: E402  (after LIBSUMO_AS_TRACI and SUMO_HOME)
from sumo_rl.environment.observations import ObservationFunction  # noqa: E402

__all__ = ["ENV_ID", "JUNCTIONS", "VIEW_SIZE", "WAIT_FLOOR_S", "JunctionObservation", "SumoGridEnv",
           "grid_reward", "junction_waiting_time", "net_files"]

ENV_ID = "F2C/SumoGrid2x2-v0"
JUNCTIONS = ("1", "2", "5", "6")
"""The grid's traffic-light ids in view order (junction_1, junction_2, junction_5, junction_6)."""
VIEW_SIZE = 21
N_PHASES = 4
WAIT_FLOOR_S = 1.0
"""Waiting times below this (seconds) count as this in ``1 / W``: a junction with no waiting vehicle gives 1."""


def net_files() -> tuple[Path, Path]:
    """(net, routes) of SUMO-RL's 2x2 grid."""
    d = Path(sumo_rl.__file__).parent / "nets" / "2x2grid"
    return d / "2x2.net.xml", d / "2x2.rou.xml"


class JunctionObservation(ObservationFunction):
    """The paper's 21 numbers of one junction (module docstring): phase one-hot, phase duration in [0, 1],
    lane densities, stopped-vehicle densities."""

    def __call__(self) -> np.ndarray:
        ts = self.ts
        out = np.zeros(ts.num_green_phases + 1 + 2 * len(ts.lanes), np.float32)
        out[ts.green_phase] = 1.0
        out[ts.num_green_phases] = min(1.0, ts.time_since_last_phase_change / ts.max_green)
        n = len(ts.lanes)
        out[ts.num_green_phases + 1:ts.num_green_phases + 1 + n] = ts.get_lanes_density()
        out[ts.num_green_phases + 1 + n:] = ts.get_lanes_queue()
        return out

    def observation_space(self) -> spaces.Box:
        size = self.ts.num_green_phases + 1 + 2 * len(self.ts.lanes)
        return spaces.Box(0.0, 1.0, (size,), np.float32)


def junction_waiting_time(ts: Any) -> float:
    """W_j: summed accumulated waiting time (s) of the vehicles on the junction's incoming lanes."""
    sumo = ts.sumo
    return float(sum(sumo.vehicle.getAccumulatedWaitingTime(v)
                     for lane in ts.lanes for v in sumo.lane.getLastStepVehicleIDs(lane)))


def _inverse_wait(ts: Any) -> float:
    return 1.0 / max(junction_waiting_time(ts), WAIT_FLOOR_S)


def grid_reward(waits: Any) -> float:
    """The paper's reward (D.2) from the junctions' waiting times: ``min_j 1 / max(W_j, WAIT_FLOOR_S)``."""
    return float(min(1.0 / max(float(w), WAIT_FLOOR_S) for w in waits))


class SumoGridEnv(gym.Env):
    """SUMO-RL's 2x2 grid as one agent: ``Box(0, 1, (84,))`` observations, ``MultiDiscrete([4, 4, 4, 4])``
    actions, the paper's min-over-junctions reward (module docstring). Registered as ``F2C/SumoGrid2x2-v0``."""

    metadata = {"render_modes": []}

    def __init__(self, num_seconds: int = 3600, delta_time: int = 5, yellow_time: int = 2, min_green: int = 5,
                 max_green: int = 50, net_file: str | Path | None = None, route_file: str | Path | None = None,
                 render_mode: str | None = None):
        if render_mode is not None:
            raise ValueError(f"SumoGridEnv does not render (render_mode {render_mode!r}); use sumo-gui on the net")
        self.render_mode = None
        net, routes = net_files()
        self._kw = dict(net_file=str(net_file or net), route_file=str(route_file or routes),
                        num_seconds=int(num_seconds), delta_time=int(delta_time), yellow_time=int(yellow_time),
                        min_green=int(min_green), max_green=int(max_green), single_agent=False,
                        reward_fn=_inverse_wait, observation_class=JunctionObservation, add_system_info=False,
                        add_per_agent_info=False, sumo_warnings=False,
                        additional_sumo_cmd="--no-step-log --duration-log.disable")
        self.delta_time = int(delta_time)
        self.num_seconds = int(num_seconds)
        self.observation_space = spaces.Box(0.0, 1.0, (len(JUNCTIONS) * VIEW_SIZE,), np.float32)
        self.action_space = spaces.MultiDiscrete([N_PHASES] * len(JUNCTIONS))
        self._sumo: Any = None
        self.sumo_seed: int | None = None

    @property
    def sim(self) -> Any:
        """The SUMO-RL environment of the running episode (``.traffic_signals``, ``.sumo`` = libsumo)."""
        return self._sumo

    def _obs(self, per_ts: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([per_ts[j] for j in JUNCTIONS]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.sumo_seed = int(seed) if seed is not None else int(self.np_random.integers(2**31 - 1))
        if self._sumo is None:
            self._sumo = sumo_rl.SumoEnvironment(sumo_seed=self.sumo_seed, **self._kw)
            if tuple(self._sumo.ts_ids) != JUNCTIONS:
                raise RuntimeError(f"the net's traffic lights are {self._sumo.ts_ids}, expected {list(JUNCTIONS)}")
        obs = self._sumo.reset(seed=self.sumo_seed)
        return self._obs(obs), {"sim_time": float(self._sumo.sim_step), "sumo_seed": self.sumo_seed}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._sumo is None:
            raise RuntimeError("step() before reset()")
        a = np.asarray(action).reshape(len(JUNCTIONS))
        obs, rewards, dones, _ = self._sumo.step({j: int(a[i]) for i, j in enumerate(JUNCTIONS)})
        reward = float(min(rewards[j] for j in JUNCTIONS))
        return self._obs(obs), reward, False, bool(dones["__all__"]), {"sim_time": float(self._sumo.sim_step)}

    def close(self) -> None:
        if self._sumo is not None:
            self._sumo.close()
            self._sumo = None


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=SumoGridEnv, disable_env_checker=True)

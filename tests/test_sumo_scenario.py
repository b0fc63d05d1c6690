"""config/sumo_ros.yaml, the SUMO ROS scenario (issue 13): its hard-coded value labels are SUMO's own lanes, its
action names the env's junctions, and f2c launch starts the SUMO simulator node for it. No ROS graph; libsumo runs
one simulation per process, so the env is closed."""
from __future__ import annotations

import sys
from dataclasses import replace

import gymnasium as gym
import pytest

from f2c_core.config_files import config_path
from f2c_ros.launch.plan import DEFAULT_SCENARIO, LaunchError, LaunchPlan, scenario_file
from f2c_ros.scenario import DEFAULT_SIM_MODULE, ScenarioError, load_scenario
from sim_bridges.sumo.env import ENV_ID, JUNCTIONS  # first: it makes libsumo the traci that SUMO-RL imports

SUMO_ROS = config_path("sumo_ros.yaml")
SCEN = load_scenario(SUMO_ROS)


def test_the_scenario_is_the_sumo_grid_at_5_s_per_tick():
    assert (SCEN.name, SCEN.views_path, SCEN.tick_hz, SCEN.stamp_ns(3)) == ("sumo", config_path("sumo.yaml"), 0.2,
                                                                            15_000_000_000)
    assert SCEN.view_names == ["junction_1", "junction_2", "junction_5", "junction_6"]
    assert SCEN.belief.window_s < 1 / SCEN.tick_hz                    # only a tick's own message counts
    assert (SCEN.sim.mode, SCEN.sim.max_episode_steps, SCEN.sim.module) == ("lockstep", 720, "sim_bridges.sumo.node")
    assert 1 / (SCEN.tick_hz * SCEN.sim.real_time_factor) == pytest.approx(0.2)   # free mode: a tick per 0.2 wall s
    assert SCEN.model.name == "sumo_f2c.pt" and SCEN.policy.name == "sumo_latent_ppo.zip"
    for spec in SCEN.sensors.values():
        assert (spec.type, spec.field, len(spec.names), spec.rate_hz) == ("f2c_msgs/msg/ViewState", "data", 21, 0.2)


def test_the_value_labels_are_libsumos_controlled_lanes():
    """names = phase_0..3, phase_duration, then density_<lane> and queue_<lane> over SUMO-RL's traffic-signal lanes
    (libsumo's controlled lanes of the junction, duplicates removed, in its order), the env's 21 numbers."""
    import libsumo

    env = gym.make(ENV_ID)
    try:
        env.reset(seed=0)
        for j in JUNCTIONS:
            lanes = list(dict.fromkeys(libsumo.trafficlight.getControlledLanes(j)))
            assert lanes == list(env.unwrapped.sim.traffic_signals[j].lanes)
            want = ([f"phase_{k}" for k in range(4)] + ["phase_duration"] + [f"density_{lane}" for lane in lanes]
                    + [f"queue_{lane}" for lane in lanes])
            assert list(SCEN.sensors[f"junction_{j}"].names) == want, j
    finally:
        env.close()
    assert SCEN.action.names == JUNCTIONS                               # the env's action order


def test_the_sumo_node_refuses_another_scenario():
    from sim_bridges.sumo.node import check_scenario

    check_scenario(SCEN)
    with pytest.raises(ScenarioError, match="not the SUMO grid"):
        check_scenario(load_scenario(DEFAULT_SCENARIO))


def test_launch_starts_the_scenarios_simulator(tmp_path):
    sumo = LaunchPlan.from_scenario(SUMO_ROS, record=tmp_path / "bag", pattern="random_k:1", seed=2)
    procs = {p.name: p.argv for p in sumo.processes()}
    assert set(procs) == {"recorder", "belief", "policy", "sim", *(f"sensor:{v}" for v in SCEN.view_names)}
    assert procs["sim"][:3] == [sys.executable, "-m", "sim_bridges.sumo.node"]
    assert f"scenario:={SUMO_ROS}" in procs["sim"] and "min_subscribers:=5" in procs["sim"]
    assert "min_clock_subscribers:=2" in procs["sim"]                  # the belief node and the recorder, and
    monitored = {p.name: p.argv for p in replace(sumo, monitor=True).processes()}
    assert "min_clock_subscribers:=3" in monitored["sim"]               # the launcher's monitor (f2c launch's run)
    assert "pattern:=random_k:1" in procs["sensor:junction_2"] and "view:=junction_2" in procs["sensor:junction_2"]
    bipedal = {p.name: p.argv for p in LaunchPlan.from_scenario(DEFAULT_SCENARIO).processes()}
    assert bipedal["sim"][2] == "sim_bridges.bipedal.node"
    bare = tmp_path / "bare_ros.yaml"                                   # no sim.module: the generic node
    bare.write_text(SUMO_ROS.read_text().replace("  module: sim_bridges.sumo.node", "")
                    .replace("views: sumo.yaml", f"views: {config_path('sumo.yaml')}"))
    assert LaunchPlan.from_scenario(bare).sim_module == DEFAULT_SIM_MODULE == "sim_bridges.sim_node"
    bare.write_text(bare.read_text().replace("sim:", "sim:\n  module: not a module"))
    with pytest.raises(ScenarioError, match="sim.module must be a Python module name"):
        LaunchPlan.from_scenario(bare)


def test_the_scenario_shortcut():
    assert scenario_file(None, "sumo") == SUMO_ROS and scenario_file(None, None) == DEFAULT_SCENARIO
    assert scenario_file("x.yaml", None).name == "x.yaml"
    with pytest.raises(LaunchError, match=r"known: \[.*'bipedal'.*'sumo'"):
        scenario_file(None, "carla")
    with pytest.raises(LaunchError, match="not both"):
        scenario_file("x.yaml", "sumo")

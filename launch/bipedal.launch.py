"""ros2 launch f2c_ros bipedal.launch.py [scenario:=SCENARIO_ROS_YAML] [drop:=lidar] [drop_after:=25.0]
[record:=bags/run1] [mode:=free] [episodes:=2]

The same graph as ``f2c launch`` for machines with ros2 launch: simulator, one sensor process per view of
the scenario, belief node, policy node and (with ``record:=DIR``) the recorder. Any scenario runs:
``scenario:=`` (default: the package's ``config/bipedal_ros.yaml``; ``sumo.launch.py`` is this file with the
package's ``config/sumo_ros.yaml``) names the sensors (its ``sensors:`` block) and the simulator node (its
``sim.module``, started as that module's console script: :data:`SIM_EXECUTABLES`; a module without one runs as
``python -m MODULE``). ``mode:=`` empty takes the scenario's ``sim.mode``. ``drop:=VIEW`` stops that sensor
``drop_after`` wall seconds after launch (ros2 launch timers are wall time; ``f2c launch --drop`` follows the
sim clock).
"""
import sys
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch.actions import (
    DeclareLaunchArgument,
    EmitEvent,
    ExecuteProcess,
    OpaqueFunction,
    RegisterEventHandler,
    Shutdown,
    TimerAction,
)
from launch.event_handlers import OnProcessExit
from launch.events import matches_action
from launch.events.process import ShutdownProcess
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

PKG = "f2c_ros"
SIM_EXECUTABLES = {
    "sim_bridges.sim_node": "f2c-sim",           # f2c-sim is the generic node; -p scenario:= picks the simulator
    "sim_bridges.bipedal.node": "f2c-sim",
    "sim_bridges.sumo.node": "f2c-sim-sumo",     # + the SUMO grid's scenario check
    "sim_bridges.metaworld.node": "f2c-sim-metaworld",   # + the task parameter (Metaworld's cameras)
}
"""The console script (setup.py) of each simulator node module a scenario's ``sim.module`` may name."""


def _sim(module, params):
    """The simulator node of ``module``: its console script, or ``python -m module`` for a module without one."""
    exe = SIM_EXECUTABLES.get(module)
    if exe is not None:
        return Node(package=PKG, executable=exe, name="f2c_sim", output="screen", parameters=[params])
    ros_args = ["-r", "__node:=f2c_sim"]
    for k, v in params.items():
        ros_args += ["-p", f"{k}:={v}"]
    return ExecuteProcess(cmd=[sys.executable, "-m", module, "--ros-args", *ros_args], output="screen")


def _graph(context):
    from f2c_ros.scenario import load_scenario

    share = Path(get_package_share_directory(PKG))
    scenario = LaunchConfiguration("scenario").perform(context) or str(share / "config" / "bipedal_ros.yaml")
    scenario = str(Path(scenario).expanduser().resolve())
    scen = load_scenario(scenario)        # validated: its sensors and its simulator node
    views = list(scen.view_names)
    common = {"scenario": scenario}
    actions = []
    record = LaunchConfiguration("record").perform(context)
    if record:
        actions.append(ExecuteProcess(cmd=["f2c-record", "-o", record, "--all"], output="screen"))
    actions.append(Node(package=PKG, executable="f2c-belief", name="f2c_belief", parameters=[common], output="screen"))
    actions.append(Node(package=PKG, executable="f2c-policy", name="f2c_policy", parameters=[common], output="screen"))
    sensors = {}
    for v in views:
        sensors[v] = Node(package=PKG, executable="f2c-sensor", name=f"f2c_sensor_{v}",
                          parameters=[{**common, "view": v}], output="log")
        actions.append(sensors[v])
    mode = LaunchConfiguration("mode").perform(context) or scen.sim.mode
    images = [v.name for v in scen.views if v.kind == "image"]
    params = {**common, "mode": mode, "episodes": int(LaunchConfiguration("episodes").perform(context)),
              # tick 0 waits for the sensors and the belief node (and the recorder when recording): the vector
              # views' sensors on the observation, each camera sensor on its view's ground-truth frames
              "min_subscribers": len(views) - len(images) + int(bool(record)),
              "min_clock_subscribers": 1 + int(bool(record))}
    if images:
        params["min_camera_subscribers"] = 1 + int(bool(record))
    sim = _sim(scen.sim.module, params)
    actions.append(sim)
    actions.append(RegisterEventHandler(OnProcessExit(target_action=sim, on_exit=[Shutdown()])))
    drop = LaunchConfiguration("drop").perform(context)
    if drop:
        if drop not in sensors:
            raise RuntimeError(f"drop:={drop}: unknown view; views: {views}")
        period = float(LaunchConfiguration("drop_after").perform(context))
        actions.append(TimerAction(period=period, actions=[
            EmitEvent(event=ShutdownProcess(process_matcher=matches_action(sensors[drop])))]))
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="", description="scenario YAML (default: the package's)"),
        DeclareLaunchArgument("mode", default_value="free",
                              description="simulator mode: free or lockstep (empty: the scenario's sim.mode)"),
        DeclareLaunchArgument("episodes", default_value="2", description="episodes to run (0 = until stopped)"),
        DeclareLaunchArgument("drop", default_value="", description="view whose sensor to stop"),
        DeclareLaunchArgument("drop_after", default_value="25.0", description="wall seconds before the drop"),
        DeclareLaunchArgument("record", default_value="", description="record every topic into this bag directory"),
        OpaqueFunction(function=_graph),
    ])

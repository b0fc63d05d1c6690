"""ros2 launch f2c_ros bipedal.launch.py [drop:=lidar] [drop_after:=25.0] [record:=bags/run1] [mode:=free]

The same graph as ``f2c launch`` for machines with ros2 launch: simulator, one sensor process per view of
the scenario, belief node, policy node and (with ``record:=DIR``) the recorder. ``drop:=VIEW`` stops that
sensor ``drop_after`` wall seconds after launch (ros2 launch timers are wall time; ``f2c launch --drop``
follows the sim clock).
"""
from pathlib import Path

import yaml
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


def _graph(context):
    share = Path(get_package_share_directory(PKG))
    scenario = LaunchConfiguration("scenario").perform(context) or str(share / "config" / "bipedal_ros.yaml")
    with open(scenario) as f:
        views = list(yaml.safe_load(f)["sensors"])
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
    sim = Node(package=PKG, executable="f2c-sim", name="f2c_sim", output="screen",
               parameters=[{**common, "mode": LaunchConfiguration("mode").perform(context),
                            "episodes": int(LaunchConfiguration("episodes").perform(context)),
                            # tick 0 waits for the sensors and the belief node (and the recorder when recording)
                            "min_subscribers": len(views) + int(bool(record)),
                            "min_clock_subscribers": 1 + int(bool(record))}])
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
        DeclareLaunchArgument("mode", default_value="free", description="simulator mode: free or lockstep"),
        DeclareLaunchArgument("episodes", default_value="2", description="episodes to run (0 = until stopped)"),
        DeclareLaunchArgument("drop", default_value="", description="view whose sensor to stop"),
        DeclareLaunchArgument("drop_after", default_value="25.0", description="wall seconds before the drop"),
        DeclareLaunchArgument("record", default_value="", description="record every topic into this bag directory"),
        OpaqueFunction(function=_graph),
    ])

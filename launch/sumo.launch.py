"""ros2 launch f2c_ros sumo.launch.py [record:=bags/sumo1] [mode:=lockstep] [episodes:=2] [drop:=junction_2]
[drop_after:=25.0] [scenario:=SCENARIO_ROS_YAML]

The SUMO 2x2 traffic grid graph (issue 13): ``bipedal.launch.py`` (the generic graph: every launch argument is
its) with ``scenario`` defaulting to the package's ``config/sumo_ros.yaml``: the simulator ``f2c-sim-sumo``
(its ``sim.module``, sim_bridges.sumo.node), one sensor per junction, the belief node and the policy node with the
scenario's SUMO models. Same as ``ros2 launch f2c_ros bipedal.launch.py scenario:=.../sumo_ros.yaml``.
"""
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource

from launch import LaunchDescription

PKG = "f2c_ros"


def generate_launch_description():
    share = Path(get_package_share_directory(PKG))
    return LaunchDescription([
        # declared first, so the included file's own (empty) default of `scenario` does not apply
        DeclareLaunchArgument("scenario", default_value=str(share / "config" / "sumo_ros.yaml"),
                              description="scenario YAML (default: the package's config/sumo_ros.yaml)"),
        IncludeLaunchDescription(PythonLaunchDescriptionSource(str(share / "launch" / "bipedal.launch.py"))),
    ])

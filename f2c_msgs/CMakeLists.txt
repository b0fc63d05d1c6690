cmake_minimum_required(VERSION 3.16)
project(f2c_msgs)

# Built by scripts/build_msgs.sh (plain CMake + Ninja against the ros-jazzy-* wheels in the venv) or by colcon on a
# ROS machine. The .msg files are installed to share/f2c_msgs/msg/ too: the bag writer embeds their text in bags.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Belief.msg"
  "msg/EpisodeEvent.msg"
  "msg/ViewState.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

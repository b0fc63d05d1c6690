"""Simulator bridges: gymnasium wrappers and (later) ROS 2 nodes around the simulators the paper uses."""

"""Simulator bridges, one sub-package per simulator: ``bipedal`` (BipedalWalker-v3 via gymnasium). Each holds
its gymnasium wrappers and its ROS 2 simulator node."""

#!/usr/bin/env bash
# The main job (README): set-up if needed, then the live ROS 2 demo on the shipped models.
# The whole Bipedal graph runs as separate processes (simulator, 5 sensors, belief, policy, recorder),
# free-running at real time; the lidar sensor is stopped at 25 s of sim time (about halfway through the
# two episodes); everything is recorded to bags/demo_<time>/ and a plot is written next to it.
# Extra arguments go to `f2c launch` (see `f2c launch --help`), e.g. --episodes 3 --drop lidar@10.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/bootstrap.sh
source scripts/env.sh
bag="${F2C_DEMO_BAG:-bags/demo_$(date +%Y%m%d_%H%M%S)}"
exec f2c launch config/bipedal_ros.yaml --mode free --episodes 2 --drop lidar@25 --record "$bag" "$@"

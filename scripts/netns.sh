#!/usr/bin/env bash
# Runs "$@" inside a private network namespace (loopback only) with a private /dev/shm, so DDS
# discovery and Fast DDS shared-memory transport cannot reach or hear anything outside this run.
# Needs root (CI runs as root) or unprivileged user namespaces.
set -euo pipefail
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 1 ))}"
if [ "$(id -u)" = 0 ]; then ns=(unshare -n -m --propagation private); else ns=(unshare -r -n -m --propagation private); fi
exec "${ns[@]}" bash -c 'ip link set lo up && mount -t tmpfs -o size=2g tmpfs /dev/shm && exec "$@"' netns "$@"

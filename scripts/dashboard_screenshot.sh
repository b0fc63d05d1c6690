#!/usr/bin/env bash
# Screenshot of `f2c dashboard` on a live graph, for the README: docs/dashboard.png.
#   bash scripts/dashboard_screenshot.sh [OUT.png] [SECONDS]
# Runs, inside a private network namespace (scripts/netns.sh): the Bipedal graph free-running on the shipped models
# with per-view information on and the lidar sensor stopped at 12 s sim time, `f2c dashboard` on a loopback port,
# then headless Chromium (Debian's `chromium` package: apt-get install chromium) loads the page after SECONDS
# (default 30) and saves the screenshot. Nothing leaves the namespace.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$(realpath -m "${1:-$here/docs/dashboard.png}")"
secs="${2:-30}"
command -v chromium >/dev/null || { echo "dashboard_screenshot.sh: needs chromium (apt-get install chromium)" >&2; exit 2; }
if [ -z "${F2C_IN_NETNS:-}" ]; then
  exec env F2C_IN_NETNS=1 bash "$here/scripts/netns.sh" bash "$0" "$out" "$secs"
fi
cd "$here"
source scripts/env.sh >/dev/null
cd "$here"
port=8765
f2c dashboard --port "$port" > /tmp/f2c_dashboard_shot.log 2>&1 &
dash=$!
sleep 3
f2c launch --mode free --episodes 0 --belief-param view_information:=true --drop lidar@12 --no-monitor \
  --max-seconds $((secs + 15)) > /tmp/f2c_launch_shot.log 2>&1 &
graph=$!
sleep "$secs"
timeout 60 chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1280,980 \
  --virtual-time-budget=10000 --screenshot="$out" "http://127.0.0.1:$port/?once" 2>/dev/null
kill -INT "$graph" "$dash" 2>/dev/null || true
wait "$graph" "$dash" 2>/dev/null || true
echo "wrote $out"

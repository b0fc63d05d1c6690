#!/usr/bin/env bash
# Creates .venv (if missing) and installs the pinned dependencies, then builds the f2c_msgs interface package into it
# (scripts/build_msgs.sh). Idempotent: a second run is fast (no pip while its stamp is newer than requirements.txt,
# constraints.txt and setup.py; build_msgs.sh skips while its own stamp matches the f2c_msgs/ sources).
# torch is pinned FIRST so no later requirement pulls a CUDA build (see README, "Set-up"); requirements.txt holds the
# direct dependencies, constraints.txt the version of every package of the tested environment.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${F2C_VENV:-$here/.venv}"
stamp="$venv/.f2c-installed"
req="$here/requirements.txt"
constraints="$here/constraints.txt"
if ! { [ -f "$stamp" ] && [ "$stamp" -nt "$req" ] && [ "$stamp" -nt "$constraints" ] \
  && [ "$stamp" -nt "$here/setup.py" ]; }; then
  python3 -m venv "$venv"
  pip() { "$venv/bin/python" -m pip --disable-pip-version-check -q "$@"; }
  echo "[f2c] installing into $venv (torch first, then requirements.txt)" >&2
  pip install torch==2.13.0
  pip install -r "$req" -c "$constraints"
  pip install -e "$here" --no-deps
  touch "$stamp"
fi
VIRTUAL_ENV="$venv" bash "$here/scripts/build_msgs.sh"

#!/usr/bin/env bash
# The main job (README): set-up if needed, then a short pretraining run + missing-view evaluation.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/bootstrap.sh
source scripts/env.sh
exec f2c demo --out "${F2C_DEMO_OUT:-runs/demo}" "$@"

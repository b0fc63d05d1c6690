#!/usr/bin/env bash
# The earlier main job: a short F2C + SLAC pretraining on generated data and a missing-view evaluation.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/bootstrap.sh
source scripts/env.sh
exec f2c demo --out "${F2C_DEMO_OUT:-runs/demo}" "$@"

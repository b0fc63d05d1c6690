#!/usr/bin/env bash
# The test command (README): set-up if needed, lint, then the whole suite in a private network namespace.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/bootstrap.sh
source scripts/env.sh
ruff check .
lint-imports --no-cache   # the import contracts of pyproject.toml (layers, no cycles)
bash scripts/netns.sh python -m pytest -q "$@"

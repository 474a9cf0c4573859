#!/usr/bin/env bash
# The project's test command: set everything up, then lint, format check, type check and the suite.
set -euo pipefail
cd "$(dirname "$0")/.."
EXTRAS=dev,rl bash scripts/bootstrap.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
bash scripts/typecheck.sh
.venv/bin/python -m pytest "$@"

#!/usr/bin/env bash
# The project's test command: set everything up, then lint, format check, type check and the suite.
set -euo pipefail
cd "$(dirname "$0")/.."
# the viewer's browser tests drive Debian's Chromium (never a downloaded browser)
if [ ! -x /usr/bin/chromium ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq && apt-get install -y -qq --no-install-recommends chromium
fi
EXTRAS=dev,embedded,openai,rl,view,ray,train bash scripts/bootstrap.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
bash scripts/typecheck.sh
.venv/bin/python -m pytest "$@"

#!/usr/bin/env bash
# mypy does not understand setuptools' package-dir mapping (env/ -> escagent.env, ...), so check a
# symlink tree laid out like the installed package.
set -euo pipefail
cd "$(dirname "$0")/.."
tree=build/typecheck
rm -rf "$tree"
mkdir -p "$tree"
cp -rs "$PWD/escagent" "$tree/escagent"
for folder in env memory prompts levels; do
  cp -rs "$PWD/$folder" "$tree/escagent/$folder"
done
find "$tree" -name __pycache__ -prune -exec rm -rf {} +
.venv/bin/mypy "$tree/escagent"

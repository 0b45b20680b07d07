#!/usr/bin/env bash
# The whole test suite: lint (ruff, mypy), every test on bpy 5.0.1, then the bpy-dependent tests on the
# newest 4.5 and 4.2 LTS releases. Extra arguments go to pytest (e.g. -m slow).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
lines="${SOURCE_PHONG_BLENDER_LINES:-5.0 4.5 4.2}"
status=0
first=1
for line in $lines; do
  source scripts/venv.sh "$line"
  if [ "$first" = 1 ]; then
    echo "== ruff ==" && "$VENV/bin/ruff" check . || status=1
    echo "== mypy (source_phong_addon/core, [tool.mypy] in pyproject.toml) ==" && "$PY" -m mypy || status=1
    echo "== pytest on bpy $line (all tests) ==" 
    "$PY" -m pytest "$@" || status=1
    first=0
  else
    echo "== pytest on bpy $line (bpy-dependent tests) =="
    "$PY" -m pytest -m "bpy and not slow" "$@" || status=1
  fi
done
exit $status

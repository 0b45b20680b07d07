#!/usr/bin/env bash
# Create (or reuse) the virtual environment for one Blender line: .venv-<line>/
# Usage: source scripts/venv.sh 5.0   -> sets $VENV and $PY
# Reinstalls only when the pinned requirement files change (hash stamp); the package itself
# is installed editable, so code changes need no reinstall.
set -euo pipefail
line="${1:-5.0}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
req_line="$root/requirements/bpy-$line.txt"
[ -f "$req_line" ] || { echo "no requirements for Blender $line ($req_line)" >&2; exit 2; }
VENV="$root/.venv-$line"
PY="$VENV/bin/python"
stamp="$VENV/.requirements.sha256"
want="$(cat "$root/requirements/common.txt" "$req_line" | sha256sum | cut -d' ' -f1)"
if [ ! -x "$PY" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "[venv] creating $VENV (bpy from $req_line)" >&2
  python3.11 -m venv "$VENV"
  "$PY" -m pip install -q --disable-pip-version-check -r "$root/requirements/common.txt" -r "$req_line"
  "$PY" -m pip install -q --disable-pip-version-check --no-deps -e "$root"
  echo "$want" > "$stamp"
fi
export VENV PY

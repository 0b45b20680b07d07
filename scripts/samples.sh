#!/usr/bin/env bash
# The main job on the bundled samples: regenerate their textures if missing, render every
# material in sample_vmts/ headless, write a contact sheet PNG and print an accuracy summary.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
source scripts/venv.sh 5.0
"$PY" -m source_phong_addon render sample_vmts --out out/samples --resolution 128 "$@"

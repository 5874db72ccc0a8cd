#!/usr/bin/env bash
# Build cdray (cached venv build/venv-cp311) and render the bundled sample to out/demo.png.
#   bash tools/demo.sh [extra args for python -m cdray.demo]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$CDRAY_ROOT"

cdray_setup_system
cdray_setup_venv 3.11
mkdir -p out
cdray_log "running python -m cdray.demo --out out/demo.png $*"
exec "$CDRAY_PY" -m cdray.demo --out out/demo.png "$@"

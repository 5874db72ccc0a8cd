#!/usr/bin/env bash
# The README's main job: set up what is needed (system packages, build/venv-cp311 with cdray and
# bpy) and render a sample scene from blend_samples/ in the background through the Blender
# add-on (python -m addon.cli: the code path of its "Cast from Camera" button) to
#   out/demo.png    the shaded image of the scene's active camera (sRGB, transparent background)
#   out/demo.blend  the scene with the point cloud "cdray points Camera" and the cast's images
#
#   bash tools/demo.sh [extra args for python -m addon.cli, e.g. --mode zero_order --samples 3]
#   CDRAY_DEMO_SAMPLE=thin_structures bash tools/demo.sh     # or gray_phantom
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$CDRAY_ROOT"

sample="${CDRAY_DEMO_SAMPLE:-spheres}"
[[ -f "blend_samples/$sample.blend" ]] || cdray_die "no sample blend_samples/$sample.blend"

cdray_setup_system
cdray_setup_venv 3.11 bpy

# Blender (bpy) writes its user configuration here, not into ~/.config/blender.
BLENDER_USER_RESOURCES="$(mktemp -d -t cdray-blender-XXXXXX)"
export BLENDER_USER_RESOURCES
trap 'rm -rf "$BLENDER_USER_RESOURCES"' EXIT

mkdir -p out
cdray_log "running python -m addon.cli blend_samples/$sample.blend --out out/demo.png --save-blend out/demo.blend $*"
"$CDRAY_PY" -m addon.cli "blend_samples/$sample.blend" --out out/demo.png --save-blend out/demo.blend \
  --samples 2 "$@"
cdray_log "done: open out/demo.png, or out/demo.blend in Blender 5.0+ (the point cloud is plain Blender data)"

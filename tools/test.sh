#!/usr/bin/env bash
# Build cdray for CPython 3.11 and 3.13 (cached venvs under build/) and run pytest on both.
#   bash tools/test.sh [pytest args...]     e.g. bash tools/test.sh -x tests/core
# Tests under tests/addon need bpy: it is installed into the venvs only when such tests exist.
# Env: CDRAY_PYTHONS="3.11 3.13" picks the interpreters.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
cd "$CDRAY_ROOT"

cdray_setup_system

want_bpy=""
if cdray_have_addon_tests; then want_bpy=bpy; fi

# Blender (bpy) writes its user config/scripts here instead of ~/.config/blender.
BLENDER_USER_RESOURCES="$(mktemp -d -t cdray-blender-XXXXXX)"
export BLENDER_USER_RESOURCES
trap 'rm -rf "$BLENDER_USER_RESOURCES"' EXIT

declare -A pythons=()
for ver in ${CDRAY_PYTHONS:-3.11 3.13}; do
  cdray_setup_venv "$ver" $want_bpy
  pythons[$ver]="$CDRAY_PY"
done

failed=()
for ver in ${CDRAY_PYTHONS:-3.11 3.13}; do
  cdray_log "pytest on Python $ver"
  rc=0
  "${pythons[$ver]}" -m pytest "$@" || rc=$?
  # Any non-zero code fails, including 5 (no tests were collected).
  if ((rc != 0)); then
    ((rc == 5)) && cdray_log "Python $ver: pytest collected no tests (exit 5): counted as a failure"
    failed+=("$ver (exit $rc)")
  fi
done

# A whole run (no pytest arguments) also runs the benchmarks' quick mode once, as a smoke test
# of bench/ (results go to build/bench-ci, not over the committed bench/results).
if ((${#failed[@]} == 0)) && (($# == 0)) && [[ "${CDRAY_SKIP_BENCH:-0}" == 0 ]]; then
  first="${CDRAY_PYTHONS:-3.11 3.13}"; first="${first%% *}"
  cdray_log "benchmarks --quick on Python $first (results in build/bench-ci)"
  if ! CDRAY_BENCH_RESULTS="$CDRAY_ROOT/build/bench-ci" "${pythons[$first]}" bench/run.py --quick; then
    failed+=("bench --quick")
  fi
fi

if ((${#failed[@]})); then
  cdray_log "FAILED on Python ${failed[*]}"
  exit 1
fi
cdray_log "all tests passed on Python ${CDRAY_PYTHONS:-3.11 3.13}"

#!/usr/bin/env bash
# Fast incremental developer build of cdray._core (no wheel, no install).
#
#   tools/dev_build.sh                   -> build/dev,      module in cpp/python/cdray/
#   CDRAY_SANITIZE=1 tools/dev_build.sh  -> build/dev-asan, module in build/dev-asan/python/cdray/
#
# Then: PYTHONPATH=cpp/python python -c "import cdray"   (or build/dev-asan/python, see README).
# Safe to call from several shells at once: the build runs under flock build/.dev.lock.
# Extra arguments are passed to `cmake --build` (e.g. --target cdray_core, -v).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
mkdir -p build

# The Python (and pybind11) to build against: $CDRAY_PYTHON, else the dev venv, else the test venv.
PY="${CDRAY_PYTHON:-}"
if [[ -z "$PY" ]]; then
  for cand in build/venv311/bin/python build/venv-cp311/bin/python; do
    if [[ -x "$cand" ]]; then PY="$ROOT/$cand"; break; fi
  done
fi
if [[ -z "$PY" ]]; then
  echo "[cdray] dev_build: no Python found: set CDRAY_PYTHON or run 'bash tools/test.sh' once (it creates build/venv-cp311)" >&2
  exit 1
fi
PYBIND11_DIR="$("$PY" -m pybind11 --cmakedir 2>/dev/null)" || {
  echo "[cdray] dev_build: pybind11 is not installed for $PY (pip install 'pybind11>=3')" >&2
  exit 1
}
# Prefer the cmake/ninja that live next to that Python (venv), else those on PATH.
PATH="$(dirname "$PY"):$PATH"

if [[ "${CDRAY_SANITIZE:-0}" != 0 ]]; then
  BUILD_DIR=build/dev-asan
  MODULE_DIR="$ROOT/build/dev-asan/python/cdray"
  EXTRA=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DCDRAY_SANITIZE=ON "-DCDRAY_MODULE_OUTPUT_DIR=$MODULE_DIR")
else
  BUILD_DIR=build/dev
  MODULE_DIR="$ROOT/cpp/python/cdray"
  EXTRA=(-DCMAKE_BUILD_TYPE=Release -DCDRAY_SANITIZE=OFF "-DCDRAY_MODULE_OUTPUT_DIR=$MODULE_DIR")
fi

exec 9>build/.dev.lock
if ! flock -n 9; then
  echo "[cdray] dev_build: waiting for build/.dev.lock (another build is running)"
  flock 9
fi

if [[ ! -f "$BUILD_DIR/build.ninja" || ! -f "$BUILD_DIR/CMakeCache.txt" ]] \
   || ! grep -q "^Python_EXECUTABLE:[A-Z]*=$PY\$" "$BUILD_DIR/CMakeCache.txt"; then
  echo "[cdray] configuring $BUILD_DIR (python: $PY)"
  rm -f "$BUILD_DIR/CMakeCache.txt"
  cmake -S . -B "$BUILD_DIR" -G Ninja \
    "-Dpybind11_DIR=$PYBIND11_DIR" "-DPython_EXECUTABLE=$PY" \
    -DCMAKE_EXPORT_COMPILE_COMMANDS=ON "${EXTRA[@]}" >"$BUILD_DIR.configure.log" 2>&1 \
    || { cat "$BUILD_DIR.configure.log" >&2; exit 1; }
fi
cmake --build "$BUILD_DIR" -j2 "$@"

if [[ "${CDRAY_SANITIZE:-0}" != 0 ]]; then
  # Make build/dev-asan/python/cdray a full package: link the Python sources next to the module.
  find "$MODULE_DIR" -maxdepth 1 -type l ! -exec test -e {} \; -delete
  for f in "$ROOT"/cpp/python/cdray/*; do
    case "$f" in *.so|*/__pycache__) continue ;; esac
    ln -sfn "$f" "$MODULE_DIR/$(basename "$f")"
  done
fi
echo "[cdray] built $(ls "$MODULE_DIR"/_core*.so 2>/dev/null | head -1)"

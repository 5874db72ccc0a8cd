#!/usr/bin/env bash
# Build a core into /tmp/NAME/cdray for a side-by-side (A/B) timing against another build:
#
#   bash bench/profile/ab_build.sh NAME [SRC]
#
# SRC is a source tree with cpp/ and CMakeLists.txt (default: this checkout, uncommitted changes
# included); the Release build goes to /tmp/build-NAME. Then time it with PYTHONPATH=/tmp/NAME,
# e.g. `PYTHONPATH=/tmp/NAME python bench/profile/step_cost.py`, alternating with the other build.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
NAME="${1:?usage: ab_build.sh NAME [SRC]}"; SRC="${2:-$ROOT}"
PY="${CDRAY_PYTHON:-$ROOT/build/venv-cp311/bin/python}"
[[ -x "$PY" ]] || { echo "ab_build.sh: no $PY (run tools/test.sh once, or set CDRAY_PYTHON)" >&2; exit 1; }
[[ -f "$SRC/CMakeLists.txt" && -d "$SRC/cpp" ]] || { echo "ab_build.sh: $SRC has no CMakeLists.txt and cpp/" >&2; exit 1; }
rm -rf "/tmp/$NAME" "/tmp/build-$NAME"
mkdir -p "/tmp/$NAME/cdray" "/tmp/$NAME/src"
cp -r "$SRC/cpp" "$SRC/CMakeLists.txt" "/tmp/$NAME/src/"
for f in "$SRC"/cpp/python/cdray/*; do case "$f" in *.so) ;; *) cp -r "$f" "/tmp/$NAME/cdray/";; esac; done
export PATH="$(dirname "$PY"):$PATH"
cmake -S "/tmp/$NAME/src" -B "/tmp/build-$NAME" -G Ninja -Dpybind11_DIR="$("$PY" -m pybind11 --cmakedir)" \
  -DPython_EXECUTABLE="$PY" -DCMAKE_BUILD_TYPE=Release -DCDRAY_MODULE_OUTPUT_DIR="/tmp/$NAME/cdray" >"/tmp/build-$NAME.log"
cmake --build "/tmp/build-$NAME" -j2 >>"/tmp/build-$NAME.log"
echo "built /tmp/$NAME (log /tmp/build-$NAME.log)"

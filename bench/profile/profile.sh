#!/usr/bin/env bash
# Profile the core without touching cpp/: build HEAD's sources (with uncommitted changes) with -O3 -g (RelWithDebInfo, so
# pybind11 does not strip the module) into /tmp/cdray-prof, run a workload of cases.py under
# `perf record -e cpu-clock` (software clock: this VM has no hardware counters) and print the
# hottest symbols and, for one symbol, the source lines (addr2line over perf annotate).
#
#   bash bench/profile/profile.sh traverse cd 10 1  'cdray::traverse_cd<cdray::ZeroOrderVisitor<cdray::LabelGrid<unsigned char> >, cdray::DirectSteps>'
#   bash bench/profile/profile.sh render cd 5 trilinear_vertex 'cdray::TrilinearVisitor<cdray::LabelGrid<unsigned char>, false>::operator()'
#   bash bench/profile/profile.sh prepare 256 5 - 'cdray::prepare_labels<unsigned char>'
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
# The interpreter: one with pybind11 and numpy, by default the venv tools/test.sh makes.
PY="${CDRAY_PYTHON:-$ROOT/build/venv-cp311/bin/python}"
[[ -x "$PY" ]] || { echo "profile.sh: no $PY (run tools/test.sh once, or set CDRAY_PYTHON)" >&2; exit 1; }
OUT=/tmp/cdray-prof
if [[ ! -f "$OUT/py/cdray/_core.built" ]]; then
  rm -rf "$OUT" && mkdir -p "$OUT/src"
  # HEAD with the work tree's uncommitted changes (git stash create makes that commit, or nothing)
  rev="$(git -C "$ROOT" stash create)"; git -C "$ROOT" archive "${rev:-HEAD}" | tar -x -C "$OUT/src"
  PATH="$(dirname "$PY"):$PATH" cmake -S "$OUT/src" -B "$OUT/build" -G Ninja -Dpybind11_DIR="$("$PY" -m pybind11 --cmakedir)" \
    -DPython_EXECUTABLE="$PY" -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O3 -g -DNDEBUG" \
    -DCDRAY_MODULE_OUTPUT_DIR="$OUT/py/cdray" >"$OUT/configure.log"
  PATH="$(dirname "$PY"):$PATH" cmake --build "$OUT/build" -j2 >"$OUT/build.log"
  for f in "$OUT"/src/cpp/python/cdray/*; do case "$f" in *.so) ;; *) ln -sfn "$f" "$OUT/py/cdray/";; esac; done
  touch "$OUT/py/cdray/_core.built"
fi
case="$1"; a="$2"; reps="$3"; extra="${4:--}"; sym="${5:-}"
[[ "$extra" == "-" ]] && extra=""
rm -rf ~/.debug  # perf's build-id cache would otherwise annotate an older build of the same path
PYTHONPATH="$OUT/py" perf record -q -e cpu-clock -F 4000 -o "$OUT/perf.data" "$PY" "$ROOT/bench/profile/cases.py" "$case" "$a" "$reps" $extra
perf report -i "$OUT/perf.data" --no-children --sort symbol -F overhead,sample,sym 2>/dev/null | grep -E "^ +[0-9]+\.[0-9]+%" | sort -rn | head -15 | cut -c1-160 || true
if [[ -n "$sym" ]]; then
  echo "--- source lines of $sym (% of its samples)"
  CDRAY_PROF_SO="$(ls "$OUT"/py/cdray/_core*.so)" python3 "$ROOT/bench/profile/perf_lines.py" "$OUT/perf.data" "$sym" 25
fi

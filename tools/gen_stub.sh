#!/usr/bin/env bash
# Regenerate the typed stub cpp/python/cdray/_core.pyi from the built module (pybind11-stubgen).
#
#   tools/gen_stub.sh          dev build (tools/dev_build.sh), then write cpp/python/cdray/_core.pyi
#   tools/gen_stub.sh OUTDIR   write OUTDIR/_core.pyi instead (tests/test_stub.py compares the two)
#
# CDRAY_STUB_PYTHON=/path/to/python: use the cdray installed for that interpreter, no dev build.
# Commit the regenerated stub together with the binding change that altered it.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
OUT="${1:-$ROOT/cpp/python/cdray}"

# The one place where the stubgen options live.
STUBGEN_ARGS=(--exit-code)

if [[ -n "${CDRAY_STUB_PYTHON:-}" ]]; then
  PY="$CDRAY_STUB_PYTHON"
else
  bash tools/dev_build.sh >/dev/null
  PY="${CDRAY_PYTHON:-}"
  if [[ -z "$PY" ]]; then
    for cand in build/venv311/bin/python build/venv-cp311/bin/python; do
      if [[ -x "$cand" ]]; then PY="$ROOT/$cand"; break; fi
    done
  fi
  export PYTHONPATH="$ROOT/cpp/python${PYTHONPATH:+:$PYTHONPATH}"
fi

TMP="$(mktemp -d -t cdray-stub-XXXXXX)"
trap 'rm -rf "$TMP"' EXIT
"$PY" -m pybind11_stubgen "${STUBGEN_ARGS[@]}" -o "$TMP" cdray._core >"$TMP/stubgen.log" 2>&1 \
  || { cat "$TMP/stubgen.log" >&2; echo "[cdray] gen_stub: pybind11-stubgen failed" >&2; exit 1; }
mkdir -p "$OUT"
cp "$TMP/cdray/_core.pyi" "$OUT/_core.pyi"
echo "[cdray] wrote $OUT/_core.pyi"

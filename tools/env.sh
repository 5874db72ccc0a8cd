# Common set-up for tools/demo.sh and tools/test.sh (source it, don't run it).
#
#   cdray_setup_system           apt-get installs what a fresh Debian lacks (libglm-dev, g++, cmake)
#   cdray_setup_venv 3.11 [bpy]  build/venv-cp311 with cdray[test] installed (and bpy if asked);
#                                reinstalls only when the sources changed since the last install
#
# Everything is cached under build/ (git-ignored); a second run only hashes the sources.

CDRAY_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# The bpy wheel for each interpreter, pinned here only. Blender 4.2-5.0 embed Python 3.11,
# Blender 5.1+ embed Python 3.13 (bpy on PyPI: 5.0.x is the last for cp311).
CDRAY_BPY_cp311="bpy==5.0.1"
CDRAY_BPY_cp313="bpy==5.3.0"

# At most two compile jobs (the machines have two cores shared with other work).
export CMAKE_BUILD_PARALLEL_LEVEL="${CMAKE_BUILD_PARALLEL_LEVEL:-2}"
export PIP_DISABLE_PIP_VERSION_CHECK=1

cdray_log() { echo "[cdray] $*"; }
cdray_die() { echo "[cdray] error: $*" >&2; exit 1; }

cdray_sudo() {
  if [[ "$(id -u)" == 0 ]]; then "$@"; else sudo "$@"; fi
}

# glm's CMake package (glmConfig.cmake / glm-config.cmake) in the usual prefixes, or glm_DIR.
cdray_have_glm() {
  local d
  if [[ -n "${glm_DIR:-}" && ( -f "$glm_DIR/glmConfig.cmake" || -f "$glm_DIR/glm-config.cmake" ) ]]; then
    return 0
  fi
  for d in /usr/share/cmake/glm /usr/lib/cmake/glm /usr/lib/*/cmake/glm /usr/share/glm \
           /usr/local/share/cmake/glm /usr/local/lib/cmake/glm /usr/local/lib/*/cmake/glm; do
    [[ -f "$d/glmConfig.cmake" || -f "$d/glm-config.cmake" ]] && return 0
  done
  return 1
}

cdray_setup_system() {
  local missing=()
  cdray_have_glm || missing+=(libglm-dev)
  command -v c++ >/dev/null 2>&1 || missing+=(g++)
  command -v cmake >/dev/null 2>&1 || missing+=(cmake)
  command -v ninja >/dev/null 2>&1 || missing+=(ninja-build)
  if ((${#missing[@]})); then
    command -v apt-get >/dev/null 2>&1 \
      || cdray_die "missing ${missing[*]} and no apt-get: install them by hand (glm: pass glm_DIR)"
    cdray_log "installing ${missing[*]} (apt-get)"
    cdray_sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive cdray_sudo apt-get install -y -qq "${missing[@]}" >/dev/null
  fi
}

# Print the path of a CPython VER (e.g. 3.11): pyenv's newest 3.11.x, else python3.11 on PATH.
cdray_find_python() {
  local ver="$1" cand root
  local -a cands=()
  root="$(pyenv root 2>/dev/null || echo "$HOME/.pyenv")"
  if [[ -d "$root/versions" ]]; then
    while IFS= read -r cand; do cands+=("$cand"); done < <(
      ls -d "$root/versions/$ver".*/bin/"python$ver" 2>/dev/null | sort -rV)
  fi
  cand="$(command -v "python$ver" 2>/dev/null)" && cands+=("$cand")
  for cand in "${cands[@]}"; do
    # pyenv shims exist for every installed version but only run the active ones: test each.
    if "$cand" -c "import sys; sys.exit(sys.version_info[:2] != tuple(map(int, '$ver'.split('.'))))" \
         >/dev/null 2>&1; then
      echo "$cand"
      return 0
    fi
  done
  return 1
}

# Hash of everything that goes into the installed package (and of this file).
cdray_source_hash() {
  (
    cd "$CDRAY_ROOT"
    find pyproject.toml CMakeLists.txt cpp tools/env.sh -type f \
      ! -name '*.so' ! -name '*.pyc' ! -path '*/__pycache__/*' -print0 \
      | LC_ALL=C sort -z | xargs -0 sha256sum | sha256sum | cut -d' ' -f1
  )
}

# Requirements named in pyproject.toml: `build` (build-system.requires) or an extra's name.
cdray_requirements() {
  "$1" - "$CDRAY_ROOT/pyproject.toml" "$2" <<'PY'
import sys, tomllib
with open(sys.argv[1], "rb") as f:
    doc = tomllib.load(f)
what = sys.argv[2]
reqs = doc["build-system"]["requires"] if what == "build" else doc["project"]["optional-dependencies"][what]
print("\n".join(reqs))
PY
}

# Tests under tests/addon (they need bpy)?
cdray_have_addon_tests() {
  [[ -d "$CDRAY_ROOT/tests/addon" ]] \
    && [[ -n "$(find "$CDRAY_ROOT/tests/addon" -name 'test_*.py' -o -name '*_test.py' | head -1)" ]]
}

# cdray_setup_venv VER [bpy]: sets CDRAY_PY to the venv's python.
cdray_setup_venv() {
  local ver="$1" want_bpy="${2:-}" tag py venv stamp hash bpy_req="" log
  tag="cp${ver/./}"
  venv="$CDRAY_ROOT/build/venv-$tag"
  stamp="$venv/.cdray-installed"
  log="$CDRAY_ROOT/build/install-$tag.log"
  mkdir -p "$CDRAY_ROOT/build"
  if [[ -n "$want_bpy" ]]; then
    local var="CDRAY_BPY_$tag"
    bpy_req="${!var:-}"
    [[ -n "$bpy_req" ]] || cdray_die "no bpy pinned for $tag in tools/env.sh"
  fi

  # One set-up per venv at a time (several engineers may run the tests at once).
  exec {CDRAY_LOCK_FD}>"$CDRAY_ROOT/build/.venv-$tag.lock"
  flock "$CDRAY_LOCK_FD"

  if [[ ! -x "$venv/bin/python" ]] || ! "$venv/bin/python" -c \
       "import sys; sys.exit(sys.version_info[:2] != tuple(map(int, '$ver'.split('.'))))" 2>/dev/null; then
    py="$(cdray_find_python "$ver")" \
      || cdray_die "CPython $ver not found (looked in pyenv and for python$ver on PATH); install it, e.g. 'pyenv install $ver'"
    cdray_log "creating venv build/venv-$tag ($("$py" -c 'import sys; print(sys.version.split()[0])') from $py)"
    rm -rf "$venv"
    "$py" -m venv "$venv" || cdray_die "could not create $venv (Debian python: apt-get install python$ver-venv python$ver-dev)"
    "$venv/bin/python" -m pip install -q --upgrade pip >"$log" 2>&1 || { cat "$log" >&2; cdray_die "pip upgrade failed"; }
  fi
  CDRAY_PY="$venv/bin/python"

  hash="$(cdray_source_hash)"
  if [[ -f "$stamp" && "$(cat "$stamp")" == "$hash" ]]; then
    cdray_log "$tag: cdray is up to date (sources unchanged)"
  else
    cdray_log "$tag: building and installing cdray (log: build/install-$tag.log) ..."
    local t0=$SECONDS
    local -a build_reqs extra=()
    mapfile -t build_reqs < <(cdray_requirements "$CDRAY_PY" build)
    [[ -n "$bpy_req" ]] && extra+=("$bpy_req")
    rm -f "$stamp"
    # Build requirements live in the venv and the build runs without isolation, so that the
    # CMake build dir build/<wheel_tag> stays valid and rebuilds are incremental.
    if ! { "$CDRAY_PY" -m pip install -q "${build_reqs[@]}" \
           && (cd "$CDRAY_ROOT" && "$CDRAY_PY" -m pip install --no-build-isolation ".[test]" "${extra[@]}"); } \
           >"$log" 2>&1; then
      tail -n 40 "$log" >&2
      cdray_die "$tag: install failed (full log: build/install-$tag.log)"
    fi
    echo "$hash" >"$stamp"
    cdray_log "$tag: installed in $((SECONDS - t0)) s"
  fi

  if [[ -n "$bpy_req" ]] && ! "$CDRAY_PY" - "$bpy_req" <<'PY'
import sys
from importlib.metadata import version, PackageNotFoundError
want = sys.argv[1].split("==")[1]
try:
    sys.exit(version("bpy") != want)
except PackageNotFoundError:
    sys.exit(1)
PY
  then
    cdray_log "$tag: installing $bpy_req (large download, once) ..."
    local -a test_reqs
    mapfile -t test_reqs < <(cdray_requirements "$CDRAY_PY" test)
    # Resolve bpy together with the test extras so that e.g. its numpy pin is honoured by all.
    "$CDRAY_PY" -m pip install -q "$bpy_req" numpy "${test_reqs[@]}" >>"$log" 2>&1 \
      || { tail -n 40 "$log" >&2; cdray_die "$tag: could not install $bpy_req"; }
  fi

  flock -u "$CDRAY_LOCK_FD"
  exec {CDRAY_LOCK_FD}>&-
}

#!/usr/bin/env bash
# Idempotent bootstrap of the DPS suite on a machine with Python 3.11 and no ROS install:
#   1. system tools (cmake, g++, make; apt-get when root),
#   2. .venv/ with Python 3.11 and every Python package pinned in requirements.lock,
#   3. the one repair of the ROS wheels' CMake export files,
#   4. colcon build of ros2_ws/ (dps_msgs, dps_sim, dps_control, dps_tools), and the -O
#      bytecode (*.opt-1.pyc) of .venv and the install, which run_case.sh's nodes read,
#   5. the live-view test client's npm packages (tests/live_client, when node/npm exist),
#   6. headless Chromium for the report page's browser test (apt-get chromium when root).
# Each step records a stamp; a second run with nothing changed redoes nothing and says so.
# Any failure prints one line naming the step (details in log/setup/<step>.log) and exits 1.
# Usage: scripts/setup.sh (no arguments; DPS_PYTHON=/path/to/python3.11 picks the
# interpreter, DPS_SETUP_QUIET=1 prints only the work that takes a while).
set -euo pipefail
case "${1:-}" in
  -h | --help) awk 'NR > 1 && /^#/ {sub(/^# ?/, ""); print; next} NR > 1 {exit}' "$0"; exit 0;;
  "") ;;
  *) echo "setup.sh: unknown argument '$1' (it takes none; see --help)" >&2; exit 2;;
esac
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$REPO/.venv"
LOGDIR="$REPO/log/setup"
mkdir -p "$LOGDIR"
QUIET=${DPS_SETUP_QUIET:-0}

say() { [ "$QUIET" = 1 ] || echo "setup: $*"; }
# Work that takes a while is announced even when quiet (a first run is not a silent minute).
announce() { echo "setup: $*"; }
fail() { echo "setup: FAILED at step '$1': $2" >&2; exit 1; }
run_step() {  # run_step NAME CMD...: run, log, fail loudly with the last log line
  local name="$1"; shift
  if ! "$@" >"$LOGDIR/$name.log" 2>&1; then
    local last; last=$(grep -v '^\s*$' "$LOGDIR/$name.log" | tail -n 1 | cut -c1-200)
    fail "$name" "${last:-no output} (full log: log/setup/$name.log)"
  fi
}
hash_of() { sha256sum "$@" | sha256sum | cut -c1-16; }

# --- 1. Python 3.11 -------------------------------------------------------------------------
PY="${DPS_PYTHON:-}"
if [ -z "$PY" ]; then
  for c in python3.11 python3; do
    if command -v "$c" >/dev/null 2>&1 && "$c" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
      PY="$(command -v "$c")"; break
    fi
  done
fi
[ -n "$PY" ] || fail python "no Python 3.11 interpreter found (ROS 2 Jazzy wheels are cp311 only; set DPS_PYTHON=/path/to/python3.11)"
"$PY" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || fail python "$PY is not Python 3.11"
"$PY" -c 'import venv, ensurepip' 2>/dev/null || fail python "$PY lacks the venv/ensurepip modules (Debian: apt-get install python3.11-venv)"

# --- 2. system packages ---------------------------------------------------------------------
missing=()
command -v cmake >/dev/null 2>&1 || missing+=(cmake)
command -v g++ >/dev/null 2>&1 || missing+=(g++)
command -v make >/dev/null 2>&1 || missing+=(make)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    say "installing system packages: ${missing[*]}"
    run_step apt-update apt-get update
    run_step apt-install env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
  else
    fail system-packages "missing ${missing[*]}; install them (e.g. sudo apt-get install ${missing[*]}) and re-run"
  fi
fi

# --- 3. virtual environment and pinned packages -----------------------------------------------
if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
  say "creating $VENV with $PY"
  rm -rf "$VENV"
  run_step venv "$PY" -m venv "$VENV"
fi
LOCK_HASH=$(hash_of "$REPO/requirements.lock")
if [ "$(cat "$VENV/.dps-lock" 2>/dev/null)" != "$LOCK_HASH" ]; then
  announce "installing the pinned Python packages (requirements.lock, about 200 wheels)" \
    "into .venv: about 2 minutes the first time"
  run_step pip-bootstrap "$VENV/bin/python" -m pip install --disable-pip-version-check pip==26.3
  run_step pip-install "$VENV/bin/python" -m pip install --disable-pip-version-check -r "$REPO/requirements.lock"
  run_step pip-check "$VENV/bin/python" -c 'import rclpy, numpy, rosbags, mcap, matplotlib, pytest, yaml, colcon_core'
  rm -f "$VENV/.dps-cmake-repair"
  echo "$LOCK_HASH" > "$VENV/.dps-lock"
else
  say "Python packages: up to date (requirements.lock unchanged), nothing reinstalled"
fi

# --- 4. CMake export repair ------------------------------------------------------------------
# The message wheels' *Export.cmake files name include dirs of the machine that built them.
if [ ! -f "$VENV/.dps-cmake-repair" ]; then
  say "repairing the wheels' CMake export files"
  PYINC=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['include'])")
  NPINC=$("$VENV/bin/python" -c "import numpy; print(numpy.get_include())")
  [ -d "$PYINC" ] || fail cmake-repair "Python headers not found at $PYINC (Debian: apt-get install python3.11-dev)"
  repair() {
    grep -rlF --include='*.cmake' '/opt/python/cp311-cp311' "$VENV" | while read -r f; do
      sed -i -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$NPINC#g" \
             -e "s#/opt/python/cp311-cp311/include/python3.11#$PYINC#g" "$f"
    done
    ! grep -rlF --include='*.cmake' '/opt/python/cp311-cp311' "$VENV"
  }
  run_step cmake-repair repair
  touch "$VENV/.dps-cmake-repair"
else
  say "CMake export repair: already applied"
fi

# --- 5. colcon build ---------------------------------------------------------------------------
WS="$REPO/ros2_ws"
SRC_HASH=$(cd "$WS" && find src -type f ! -name '*.pyc' ! -path '*/__pycache__/*' -print0 | sort -z | xargs -0 sha256sum | sha256sum | cut -c1-16)
SRC_HASH="$SRC_HASH-$LOCK_HASH"
if [ "$(cat "$WS/install/.dps-src" 2>/dev/null)" != "$SRC_HASH" ] || [ ! -f "$WS/install/setup.bash" ]; then
  announce "building ros2_ws with colcon (about 1 minute)"
  build() {
    cd "$WS"
    export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
    # shellcheck disable=SC1091
    . "$VENV/bin/activate"
    colcon --log-base "$REPO/log/colcon" build --event-handlers console_direct- \
      --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VENV/bin/python"
  }
  run_step colcon-build build
  echo "$SRC_HASH" > "$WS/install/.dps-src"
else
  say "ros2_ws: up to date (sources unchanged), nothing rebuilt"
fi
# scripts/run_case.sh and bench.sh run Python with -O (PYTHONOPTIMIZE=1), which reads only
# *.opt-1.pyc: pip does not write them, and with PYTHONDONTWRITEBYTECODE set (as on these
# machines) Python never does, so every node recompiled rclpy, numba, scipy, ... from source
# at each start (about 2 s more CPU per process). Written once per install (about 15 s).
if [ "$(cat "$WS/install/.dps-bytecode-O" 2>/dev/null)" != "$SRC_HASH" ]; then
  say "writing the -O bytecode of .venv and ros2_ws/install (for run_case.sh's nodes)"
  PURELIB=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
  run_step bytecode-O "$VENV/bin/python" -O -m compileall -q -j 0 "$PURELIB" "$WS/install"
  echo "$SRC_HASH" > "$WS/install/.dps-bytecode-O"
else
  say "-O bytecode: up to date"
fi
# --- 6. the live-view test client (Node.js; tests/test_live.py) ------------------------------
# Foxglove's own client library from the npm registry, pinned in its package-lock.json.
CLIENT="$REPO/tests/live_client"
if command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1; then
  NPM_HASH=$(hash_of "$CLIENT/package-lock.json")
  if [ "$(cat "$CLIENT/node_modules/.dps-lock" 2>/dev/null)" != "$NPM_HASH" ]; then
    announce "installing the live-view test client (tests/live_client/package-lock.json, npm ci)"
    run_step npm-ci npm ci --prefix "$CLIENT" --no-audit --no-fund
    echo "$NPM_HASH" > "$CLIENT/node_modules/.dps-lock"
  else
    say "live-view test client: up to date (package-lock.json unchanged), nothing reinstalled"
  fi
else
  say "node/npm not found: the live-view client tests (tests/test_live.py) will skip"
fi

# --- 7. the compiled kernels' cache ----------------------------------------------------------
# dps_loop.warm compiles every kernel into numba's cache (NUMBA_CACHE_DIR from env.sh, keyed
# by the kernels' sources; dps_common.jit), then checks that the colcon install the nodes
# import loads the same entries as the source tree the tests import (a few seconds); a
# marker per tree and hash says it is done.
warm() {  # warm LABEL: compile the kernels of the source tree (src) or the install
  # shellcheck disable=SC1091
  . "$REPO/scripts/env.sh"
  if [ "$1" = src ]; then
    PYTHONPATH="$(find "$WS/src" -mindepth 2 -maxdepth 2 -name setup.py -printf '%h:')$PYTHONPATH"
    export PYTHONPATH
  fi
  python -m dps_loop.warm
}
CACHE_DIR=$(warm_dir() { . "$REPO/scripts/env.sh" && python -c 'from dps_common import jit; print(jit.cache_dir())'; }; warm_dir 2>/dev/null) || CACHE_DIR=""
for tree in src install; do
  if [ -n "$CACHE_DIR" ] && [ -f "$CACHE_DIR/.warm-$tree" ]; then
    say "compiled kernels ($tree): cached, nothing compiled"
    continue
  fi
  announce "compiling the kernels for the $tree tree into the cache (src: about 3 minutes the first time)"
  t0=$(date +%s)
  ( run_step "warm-$tree" warm "$tree" )
  echo "setup: kernels compiled for the $tree tree in $(( $(date +%s) - t0 )) s ($(tail -n 1 "$LOGDIR/warm-$tree.log"))"
  [ -n "$CACHE_DIR" ] && mkdir -p "$CACHE_DIR" && touch "$CACHE_DIR/.warm-$tree"
done

# --- 8. headless Chromium (tests/test_report.py renders the report card's page) -------------
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
  say "chromium: found, nothing installed"
elif [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  announce "installing chromium (Debian package) for the report page's browser test"
  if ! env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium \
      > "$LOGDIR/apt-chromium.log" 2>&1; then
    run_step apt-update apt-get update
    run_step apt-chromium env DEBIAN_FRONTEND=noninteractive apt-get install -y \
      --no-install-recommends chromium
  fi
else
  say "chromium not found and not root: tests/test_report.py's browser check will skip" \
    "(install it: sudo apt-get install chromium)"
fi
say "ready. Source scripts/env.sh to use the suite."

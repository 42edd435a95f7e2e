#!/usr/bin/env bash
# One-command setup of the stipp workspace on a fresh Debian 12 / CPython 3.11 machine:
#   1. a venv in .venv with the pinned dependencies of requirements.lock (ROS 2 Jazzy wheels, torch CPU, ...),
#   2. the CMake include-path fix the ROS wheels need for a custom interface build,
#   3. colcon build of the workspace (stipp_msgs, stipp_field_sim, stipp_planner, and nav2_msgs
#      where no nav2_msgs is installed) into install/.
# Idempotent: a second run checks the lock's hash, skips pip, and lets colcon rebuild only what changed.
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
VENV="${STIPP_VENV:-$ROOT/.venv}"
LOCK="$ROOT/requirements.lock"
PYTHON="${PYTHON:-python3.11}"
say() { printf '[stipp setup] %s\n' "$*"; }

command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3
"$PYTHON" -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)' || {
  say "error: CPython 3.11 is required (the ROS 2 Jazzy wheels are cp311); found $("$PYTHON" --version 2>&1)"
  exit 1
}
for tool in cmake gcc g++ make; do
  command -v "$tool" >/dev/null 2>&1 || { say "error: '$tool' not found; install it (apt-get install cmake build-essential)"; exit 1; }
done

if [ ! -x "$VENV/bin/python" ]; then
  say "creating venv $VENV"
  "$PYTHON" -m venv "$VENV"
fi
want="$(sha256sum "$LOCK" | cut -d' ' -f1)"
have="$(cat "$VENV/.stipp-lock.sha256" 2>/dev/null || true)"
if [ "$want" != "$have" ]; then
  say "installing pinned dependencies from requirements.lock (cold: about 90 s)"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$LOCK"
  "$VENV/bin/python" "$ROOT/tools/fix_cmake_paths.py"
  echo "$want" > "$VENV/.stipp-lock.sha256"
else
  say "venv up to date with requirements.lock (nothing to download)"
fi

# shellcheck disable=SC1091
source "$ROOT/tools/stipp_env.sh"
say "colcon build (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, discovery $ROS_AUTOMATIC_DISCOVERY_RANGE)"
mkdir -p "$ROOT/log"
start=$(date +%s)
# Interface packages of other projects kept in src/ as fallbacks (geographic_info ros2, Nav2 jazzy):
# built only where none is installed (a ROS install with Nav2 or geographic_msgs has its own).
FALLBACK_INTERFACES="geographic_msgs nav2_msgs"
skip=()
for pkg in $FALLBACK_INTERFACES; do
  found=""
  IFS=: read -ra prefixes <<< "${AMENT_PREFIX_PATH:-}"
  for p in "${prefixes[@]}"; do
    case "$p" in "$ROOT"/install*) continue ;; esac
    [ -e "$p/share/ament_index/resource_index/packages/$pkg" ] && { found="$p"; break; }
  done
  if [ -n "$found" ]; then skip+=(--packages-skip "$pkg"); say "$pkg: using the installed one in $found"
  else say "$pkg: none installed; building the fallback src/$pkg"; fi
done
colcon build --base-paths src --event-handlers console_cohesion- summary- status- "${skip[@]}" \
  > "$ROOT/log/colcon-build.last.log" 2>&1 || { mkdir -p "$ROOT/log"; cat "$ROOT/log/colcon-build.last.log"; say "error: colcon build failed (log above)"; exit 1; }
say "colcon build done in $(( $(date +%s) - start )) s; workspace in install/"

# shellcheck shell=bash
# The one place that sets up a stipp shell: venv, ROS 2 workspace overlay, and DDS confined to loopback.
# Every entry point (make targets, tests, CI, scripts) sources this file. Source it, do not execute it.
#
#   ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   DDS discovery never leaves loopback (override by exporting
#                                             STIPP_ALLOW_NETWORK=1 and your own discovery range first).
#   FASTRTPS_DEFAULT_PROFILES_FILE            a Fast DDS profile binding sockets to 127.0.0.1 (unless set).
#   ROS_DOMAIN_ID                             kept if already set; otherwise one of its own per shell
#                                             (1..100), so parallel runs on one machine do not cross-talk.
STIPP_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export STIPP_ROOT
STIPP_VENV="${STIPP_VENV:-$STIPP_ROOT/.venv}"
export STIPP_VENV

if [ "${STIPP_ALLOW_NETWORK:-0}" != "1" ]; then
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  unset ROS_LOCALHOST_ONLY ROS_STATIC_PEERS
  # Fast DDS would still bind its unicast sockets to 0.0.0.0: this profile binds them to 127.0.0.1.
  export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$STIPP_ROOT/src/stipp_msgs/config/fastdds_loopback.xml}"
fi
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  ROS_DOMAIN_ID=$(( ($$ % 100) + 1 ))
  export ROS_DOMAIN_ID
fi
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export PYTHONDONTWRITEBYTECODE=1
export MPLBACKEND=Agg

if [ -d /opt/ros/jazzy ] && [ "${STIPP_USE_SYSTEM_ROS:-0}" = "1" ]; then
  # A normal ROS 2 Jazzy install: no venv ROS wheels (see README).
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
elif [ -x "$STIPP_VENV/bin/python" ]; then
  export VIRTUAL_ENV="$STIPP_VENV"
  export PATH="$STIPP_VENV/bin:$PATH"
  # colcon-ros derives CMAKE_PREFIX_PATH from this; the ROS wheels live in the venv prefix.
  export AMENT_PREFIX_PATH="$STIPP_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
fi
if [ -f "$STIPP_ROOT/install/setup.bash" ]; then
  # colcon's setup.bash is not `set -u` safe.
  case $- in *u*) _stipp_had_u=1; set +u ;; *) _stipp_had_u=0 ;; esac
  # shellcheck disable=SC1091
  source "$STIPP_ROOT/install/setup.bash"
  [ "$_stipp_had_u" = 1 ] && set -u
  unset _stipp_had_u
  # The installed executables by name (what `ros2 run <pkg> <exe>` would start), for this shell only.
  for _stipp_pkg in stipp_planner stipp_field_sim; do
    [ -d "$STIPP_ROOT/install/$_stipp_pkg/lib/$_stipp_pkg" ] && PATH="$STIPP_ROOT/install/$_stipp_pkg/lib/$_stipp_pkg:$PATH"
  done
  unset _stipp_pkg
  export PATH
fi

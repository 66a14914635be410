#!/usr/bin/env bash
# Creates (or refreshes) the Python environment for the rclpy tools and the interop tests:
# .venv in the repository root with rclpy (Jazzy wheels), the message packages, Fast DDS,
# pytest, numpy, matplotlib, MuJoCo (mujoco_arm.py), mcap-ros2-support (record_mcap.py),
# and this checkout's launch_scripts/ package (arm8r_tools, editable: the console scripts
# arm8r-set-goal, arm8r-obstacles, ... run the code you edit).
#
#   bash launch_scripts/setup_python.sh        # idempotent: a no-op when up to date
#   PYTHON=python3.12 bash launch_scripts/setup_python.sh
#   VENV=/tmp/venv bash launch_scripts/setup_python.sh   # another environment
#
# The package list's hash is kept in $VENV/.arm8r-requirements; when it matches, the
# imports work and arm8r_tools is this checkout's, nothing is installed again.
#
# mujoco is pinned to 3.x: the 4.x releases on the registry are empty stubs for this
# platform. Offscreen rendering (mujoco_arm.py --render/--video) uses EGL (Debian's
# libegl1 + libgl1-mesa-dri); without them mujoco_arm.py draws with matplotlib instead.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv}
PACKAGES=(
  ros-jazzy-rclpy ros-jazzy-sensor-msgs ros-jazzy-visualization-msgs
  ros-jazzy-geometry-msgs ros-jazzy-diagnostic-msgs ros-jazzy-std-msgs
  ros-jazzy-rcl-interfaces ros-jazzy-rosgraph-msgs ros-jazzy-rmw-fastrtps-cpp
  pytest pyyaml numpy matplotlib "mujoco==3.17.0" "mcap-ros2-support==0.6.0"
  # The live view's tests: a Foxglove WebSocket client and the DevTools protocol
  # (websockets), the SceneUpdate/FrameTransforms schemas decoded (protobuf).
  "websockets>=13" "protobuf>=4"
)
IMPORTS='import rclpy, sensor_msgs.msg, visualization_msgs.msg, diagnostic_msgs.msg, rosgraph_msgs.msg, pytest, yaml, numpy, matplotlib, mujoco, mcap_ros2.writer, websockets, google.protobuf'
here=$(pwd -P)/launch_scripts/arm8r_tools
tools_here() {  # is the installed arm8r_tools this checkout's?
  [[ $("$VENV/bin/python" -c 'import os, arm8r_tools; print(os.path.dirname(os.path.realpath(arm8r_tools.__file__)))' \
    2>/dev/null) == "$here" ]]
}
want=$(printf '%s\n' "${PACKAGES[@]}" | sha256sum | cut -d' ' -f1)
marker=$VENV/.arm8r-requirements
if [[ -x $VENV/bin/python && -f $marker && $(cat "$marker") == "$want" ]] \
  && "$VENV/bin/python" -c "$IMPORTS" 2>/dev/null && tools_here; then
  echo "setup_python: $VENV is up to date"
  exit 0
fi
[[ -x $VENV/bin/python ]] || "$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --upgrade pip >/dev/null 2>&1 || true
"$VENV/bin/python" -m pip install --quiet "${PACKAGES[@]}"
"$VENV/bin/python" -c "$IMPORTS"
# Editable; pip fetches a recent setuptools for the build (pyproject.toml).
"$VENV/bin/python" -m pip install --quiet --no-deps -e launch_scripts
tools_here || { echo "setup_python: arm8r_tools does not import from $here" >&2; exit 1; }
echo "$want" > "$marker"
echo "setup_python: $VENV ready ($("$VENV/bin/python" --version))"

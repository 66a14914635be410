#!/usr/bin/env bash
# Creates (or refreshes) the Python environment for the rclpy scripts and the interop
# tests: .venv in the repository root with rclpy (Jazzy wheels), the message packages,
# Fast DDS, pytest, numpy and matplotlib (record_plot.py).
#
#   bash launch_scripts/setup_python.sh        # idempotent: a no-op when up to date
#   PYTHON=python3.12 bash launch_scripts/setup_python.sh
#
# The package list's hash is kept in .venv/.arm8r-requirements; when it matches and
# rclpy imports, nothing is installed again.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
PACKAGES=(
  ros-jazzy-rclpy ros-jazzy-sensor-msgs ros-jazzy-visualization-msgs
  ros-jazzy-geometry-msgs ros-jazzy-diagnostic-msgs ros-jazzy-std-msgs
  ros-jazzy-rcl-interfaces ros-jazzy-rmw-fastrtps-cpp
  pytest numpy matplotlib
)
want=$(printf '%s\n' "${PACKAGES[@]}" | sha256sum | cut -d' ' -f1)
marker=.venv/.arm8r-requirements
if [[ -x .venv/bin/python && -f $marker && $(cat "$marker") == "$want" ]] \
  && .venv/bin/python -c 'import rclpy, sensor_msgs.msg, visualization_msgs.msg, diagnostic_msgs.msg, pytest, numpy, matplotlib' 2>/dev/null; then
  echo "setup_python: .venv is up to date"
  exit 0
fi
[[ -x .venv/bin/python ]] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip >/dev/null 2>&1 || true
.venv/bin/python -m pip install --quiet "${PACKAGES[@]}"
.venv/bin/python -c 'import rclpy, sensor_msgs.msg, visualization_msgs.msg, diagnostic_msgs.msg, pytest, numpy, matplotlib'
echo "$want" > "$marker"
echo "setup_python: .venv ready ($(.venv/bin/python --version))"

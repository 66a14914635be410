#!/usr/bin/env bash
# A bounded demo: starts the node (release) on the default scenario, then an rclpy client
# that moves the goal around and sweeps a moving obstacle; records a PNG of the run.
#
#   bash launch_scripts/setup_python.sh      # once
#   bash launch_scripts/demo.sh              # 30 s; DEMO_SECONDS=60 for longer
#   DEMO_PARAMS=config/FILE.yaml bash launch_scripts/demo.sh   # another scenario
#
# Ctrl-C stops everything cleanly. Output: out/demo.png.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_TOTAL=${DEMO_SECONDS:-30}
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export ROS_DISTRO=${ROS_DISTRO:-jazzy}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( $$ % 100 + 1 ))}
PY=.venv/bin/python
[[ -x $PY ]] || { echo "run launch_scripts/setup_python.sh first" >&2; exit 1; }
# Build first: run_node.sh would build too, but the client and recorder must not start
# their clocks while a fresh checkout compiles.
bash launch_scripts/build_release.sh
echo "demo on ROS_DOMAIN_ID=$ROS_DOMAIN_ID for ${SECONDS_TOTAL} s"
launch_scripts/run_node.sh ${DEMO_PARAMS:-} &
NODE=$!
RECORD=
cleanup() {
  [[ -n $RECORD ]] && kill -INT "$RECORD" 2>/dev/null || true
  kill -INT "$NODE" 2>/dev/null || true
  wait "$NODE" 2>/dev/null || true
}
trap cleanup EXIT
trap 'exit 130' INT TERM
$PY launch_scripts/record_plot.py --seconds "$((SECONDS_TOTAL + 1))" --out out/demo.png &
RECORD=$!
$PY launch_scripts/demo_client.py --seconds "$SECONDS_TOTAL"
wait "$RECORD" || true
RECORD=

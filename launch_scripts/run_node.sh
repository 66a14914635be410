#!/usr/bin/env bash
# Runs the arm8r ROS 2 node (release build, built first if needed) with DDS kept on
# loopback unless your environment says otherwise.
#
#   launch_scripts/run_node.sh                       # embedded default scenario
#   launch_scripts/run_node.sh config/FILE.yaml      # a ROS 2 params file
#   launch_scripts/run_node.sh FILE.yaml --ros-args -r __ns:=/left   # + ROS arguments
#   ROS_DOMAIN_ID=7 launch_scripts/run_node.sh       # another domain
#
# Ctrl-C (SIGINT) or SIGTERM stops it cleanly within a second.
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export ROS_DISTRO=${ROS_DISTRO:-jazzy}
TARGET=${CARGO_TARGET_DIR:-target}
bash launch_scripts/build_release.sh
BIN=("$TARGET/release/arm8r" node)
if [[ $# -ge 1 ]]; then
  exec "${BIN[@]}" --params-file "$1" "${@:2}"
else
  exec "${BIN[@]}"
fi

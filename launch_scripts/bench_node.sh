#!/usr/bin/env bash
# Benchmark of the release node at 100 Hz and 1 kHz as an rclpy subscriber sees it
# (rate, jitter, latency, goal-to-reaction latency, CPU). A benchmark, not a test.
#
#   bash launch_scripts/bench_node.sh                       # 10 s per rate, 20 goal trials
#   bash launch_scripts/bench_node.sh --seconds 30 --json out/bench.json
set -euo pipefail
cd "$(dirname "$0")/.."
TARGET=${CARGO_TARGET_DIR:-target}
cargo build --release --quiet --bin arm8r
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export ROS_DISTRO=${ROS_DISTRO:-jazzy}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( $$ % 100 + 1 ))}
exec .venv/bin/python benches/node_rate.py --bin "$TARGET/release/arm8r" "$@"

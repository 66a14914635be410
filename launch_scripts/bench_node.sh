#!/usr/bin/env bash
# Benchmark of the release node at 100 Hz and 1 kHz as an rclpy subscriber sees it, next to
# a bare C loop sleeping to absolute deadlines (benches/bare_loop.c, compiled here with gcc)
# in the same run, rounds interleaved: stamp period spread node vs bare loop and the ratio,
# missed ticks, goal -> first reacting JointState, dropped publishes, CPU. A benchmark,
# not a test. Options go to benches/node_rate.py:
#
#   bash launch_scripts/bench_node.sh                       # 4 rounds x 5 s per rate, 40 goal trials
#   bash launch_scripts/bench_node.sh --rounds 6 --json out/bench.json
#   bash launch_scripts/bench_node.sh --spin-us 50          # sleep-then-spin, both sides
#   bash launch_scripts/bench_node.sh --realtime-priority 80   # SCHED_FIFO, both sides
set -euo pipefail
cd "$(dirname "$0")/.."
TARGET=${CARGO_TARGET_DIR:-target}
bash launch_scripts/build_release.sh
mkdir -p "$TARGET"
gcc -O2 -Wall -o "$TARGET/bare_loop" benches/bare_loop.c
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export ROS_DISTRO=${ROS_DISTRO:-jazzy}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( $$ % 100 + 1 ))}
exec .venv/bin/python benches/node_rate.py --bin "$TARGET/release/arm8r" --bare "$TARGET/bare_loop" "$@"

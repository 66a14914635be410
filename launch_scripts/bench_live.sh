#!/usr/bin/env bash
# The 1 kHz loop's missed ticks with the live view watched (a Foxglove client; a client
# that stalls) and not, in the same run, phases interleaved (benches/live_view.py). A
# benchmark, not a test: it prints figures (docs/live-view.md).
#
#   bash launch_scripts/bench_live.sh                    # 3 rounds x 8 s per phase at 1 kHz
#   bash launch_scripts/bench_live.sh --rounds 5 --json out/live-bench.json
set -euo pipefail
cd "$(dirname "$0")/.."
TARGET=${CARGO_TARGET_DIR:-target}
cargo build --release --quiet --bin arm8r
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export ROS_DISTRO=${ROS_DISTRO:-jazzy}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( $$ % 100 + 1 ))}
exec .venv/bin/python benches/live_view.py --bin "$TARGET/release/arm8r" "$@"

#!/usr/bin/env bash
# Installs what the tests need and runs every test: the Rust unit, property, integration
# and doc tests (default features, then the math core alone with --no-default-features),
# the colcon build of the ROS package (launch_scripts/colcon_build.sh), then the interop suite (the real node process against real ROS 2 Jazzy
# rclpy, each test on its own ROS_DOMAIN_ID, DDS confined to loopback).
#
#   ./launch_scripts/run_tests.sh
#
# Needs a Rust toolchain and CPython 3.11 with venv (the rclpy wheels are built for 3.11).
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== Python environment (.venv)"
bash launch_scripts/setup_python.sh

echo "== cargo test"
cargo test --locked

# The math core alone (no ROS, tokio or CLI crates), as a library user without ROS builds it.
echo "== cargo test --no-default-features (math core)"
cargo test --locked --no-default-features --lib --tests

# The live view's browser test (tests/interop/test_live_browser.py) drives Debian's
# chromium headless: installed here where it can be (root with apt-get); elsewhere that
# one test skips and says why.
if ! command -v chromium >/dev/null 2>&1; then
  if [[ $(id -u) == 0 ]] && command -v apt-get >/dev/null 2>&1; then
    echo "== installing chromium (apt-get)"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; } >/dev/null \
      || echo "chromium could not be installed: the live view's browser test will skip"
  else
    echo "no chromium, and no root apt-get to install it: the live view's browser test will skip"
  fi
fi

echo "== interop tests (node vs rclpy)"
cargo build --locked --bin arm8r
# The README's first run (test_first_run.py) starts the node with `cargo run --release`:
# build it here, with cargo's progress, rather than inside a test.
bash launch_scripts/build_release.sh --locked
# Whole 30 s runs of the predictive filter with its planner (ignored unoptimised).
echo "== cargo test --release --test predictive_filter"
cargo test --locked --release --test predictive_filter
target_dir=$(cargo metadata --format-version 1 --no-deps | .venv/bin/python -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
export ARM8R_BIN="$target_dir/debug/arm8r"

# The ROS package: colcon build (colcon-ros-cargo + cargo-ament-build, from the Python
# registry, in their own venv) into a workspace whose build dir is the target dir above,
# so it reuses that build; test_colcon.py runs the installed node.
echo "== colcon build (package.xml, ament_cargo)"
ARM8R_COLCON_PREFIX=$(bash launch_scripts/colcon_build.sh)
export ARM8R_COLCON_PREFIX
# Both sides confined to loopback; each test picks its own ROS_DOMAIN_ID.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_LOCALHOST_ONLY=1 ROS_DISTRO=jazzy
.venv/bin/python -m pytest tests/interop -q --ignore=tests/interop/test_mujoco_crossing.py
# The MuJoCo crossings judge contact in real time against a simulated arm: with the debug
# node a host stall once let a disc walk into a link that stood still; the release node
# (built above) is what a user runs.
echo "== MuJoCo crossings (release node)"
ARM8R_BIN="$target_dir/release/arm8r" .venv/bin/python -m pytest tests/interop/test_mujoco_crossing.py -q

#!/usr/bin/env bash
# Builds and installs arm8r as a ROS 2 package with colcon, as a user's workspace would
# (package.xml, build type ament_cargo: colcon-ros-cargo drives cargo-ament-build), into
# a workspace under the cargo target directory:
#
#   $WS/src/arm8r   -> this checkout
#   $WS/build/arm8r -> the cargo target directory, so cargo reuses what `cargo build`
#                      already compiled (seconds, not a fresh build of every crate)
#   $WS/install/arm8r/{lib/arm8r/arm8r, share/arm8r/{urdf,config,launch,package.xml}}
#
#   bash launch_scripts/colcon_build.sh    # prints the install prefix on stdout (only that)
#   WS=/tmp/ws COLCON_VENV=/tmp/cv bash launch_scripts/colcon_build.sh
#
# colcon and its Rust extensions come from the Python registry into their own venv
# ($COLCON_VENV, default .venv-colcon: colcon pins packages that need not agree with
# rclpy's); cargo-ament-build comes with colcon-ros-cargo there, else `cargo install`.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd -P)
PYTHON=${PYTHON:-python3}
COLCON_VENV=${COLCON_VENV:-.venv-colcon}
PACKAGES=(colcon-core==0.21.3 colcon-recursive-crawl==0.2.3 colcon-ros==0.5.0
  colcon-cargo==0.2.0 colcon-ros-cargo==0.2.0)
want=$(printf '%s\n' "${PACKAGES[@]}" | sha256sum | cut -d' ' -f1)
marker=$COLCON_VENV/.arm8r-requirements
if [[ ! -x $COLCON_VENV/bin/colcon || ! -f $marker || $(cat "$marker") != "$want" ]]; then
  echo "colcon_build: installing colcon into $COLCON_VENV" >&2
  "$PYTHON" -m venv "$COLCON_VENV" >&2
  "$COLCON_VENV/bin/pip" install --quiet --disable-pip-version-check "${PACKAGES[@]}" >&2
  echo "$want" > "$marker"
fi
export PATH=$(cd "$COLCON_VENV/bin" && pwd -P):$PATH
if ! cargo ament-build --help > /dev/null 2>&1; then
  echo "colcon_build: cargo install cargo-ament-build" >&2
  cargo install cargo-ament-build --locked >&2
fi

target=$(cargo metadata --format-version 1 --no-deps \
  | "$COLCON_VENV/bin/python" -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
WS=${WS:-$target/colcon-ws}
mkdir -p "$WS/src" "$WS/build"
ln -sfn "$repo" "$WS/src/arm8r"
ln -sfn "$target" "$WS/build/arm8r"
cd "$WS"
start=$EPOCHREALTIME
# No ROS installation is sourced (nothing ROS is needed to build): an empty prefix path.
if ! AMENT_PREFIX_PATH=${AMENT_PREFIX_PATH:-} colcon build --base-paths src \
    > "$WS/colcon-build.log" 2>&1; then
  tail -n 40 "$WS/colcon-build.log" >&2
  echo "colcon_build: colcon build failed (log: $WS/colcon-build.log)" >&2
  exit 1
fi
[[ -x install/arm8r/lib/arm8r/arm8r ]] || { echo "colcon_build: no installed binary" >&2; exit 1; }
awk -v a="$start" -v b="$EPOCHREALTIME" \
  'BEGIN { printf "colcon_build: colcon build of arm8r took %.1f s\n", b - a }' >&2
echo "$WS/install/arm8r"

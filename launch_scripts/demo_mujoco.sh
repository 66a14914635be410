#!/usr/bin/env bash
# The node driving the MuJoCo-simulated arm (issue 9): the node (release) in external mode
# with config/external_mujoco.yaml (layered on its defaults: qp, the safety filter on),
# launch_scripts/mujoco_arm.py as the velocity-controlled arm (joint_states at 500 Hz,
# torque-limited velocity loop, MuJoCo's own contact judge), and a disc moving back and
# forth across the arm's path (launch_scripts/moving_obstacle.py).
#
#   bash launch_scripts/setup_python.sh          # once
#   bash launch_scripts/demo_mujoco.sh           # 40 s; DEMO_SECONDS=60 for longer
#   DEMO_PARAMS="config/external_mujoco.yaml config/joint_limits.yaml" bash launch_scripts/demo_mujoco.sh
#                                                # several params files, later ones win
#
# Ctrl-C stops everything cleanly. Output in out/mujoco/: summary.json (rates, contacts,
# clearance, peak accelerations and torques, the goal), plot.png (matplotlib), and where
# offscreen OpenGL works final.png and run.gif (MuJoCo's renderer); docs/mujoco.md.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_TOTAL=${DEMO_SECONDS:-40}
PARAMS=${DEMO_PARAMS:-config/external_mujoco.yaml}
OUT=${DEMO_OUT:-out/mujoco}
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export ROS_DISTRO=${ROS_DISTRO:-jazzy}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( $$ % 100 + 1 ))}
PY=.venv/bin/python
[[ -x $PY ]] || { echo "run launch_scripts/setup_python.sh first" >&2; exit 1; }
TARGET=${CARGO_TARGET_DIR:-target}
bash launch_scripts/build_release.sh
ARGS=()
for f in $PARAMS; do ARGS+=(--params-file "$f"); done
mkdir -p "$OUT"
echo "MuJoCo demo on ROS_DOMAIN_ID=$ROS_DOMAIN_ID for ${SECONDS_TOTAL} s: node with ${PARAMS}"
"$TARGET/release/arm8r" node "${ARGS[@]}" &
NODE=$!
DISC=
cleanup() {
  [[ -n $DISC ]] && kill -INT "$DISC" 2>/dev/null || true
  kill -INT "$NODE" 2>/dev/null || true
  wait "$NODE" 2>/dev/null || true
}
trap cleanup EXIT
trap 'exit 130' INT TERM
$PY launch_scripts/moving_obstacle.py --seconds "$((SECONDS_TOTAL + 5))" &
DISC=$!
# The arm runs for the demo's time, then reports and draws (its summary is printed).
$PY launch_scripts/mujoco_arm.py --duration "$SECONDS_TOTAL" --summary "$OUT/summary.json" \
  --plot "$OUT/plot.png" --render "$OUT/final.png" --video "$OUT/run.gif"

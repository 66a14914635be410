# The node driving the MuJoCo-simulated arm (launch_scripts/mujoco_arm.py,
# launch_scripts/demo_mujoco.sh, tests/interop/test_mujoco.py) as a ros2_control
# forward_velocity_controller arm. Layered on the node's defaults (config/default.yaml:
# speeds, link thickness from the URDF, the safety filter on), so only what differs is here:
#
#   arm8r node --params-file config/external_mujoco.yaml
#
# Once the node has acceleration limits (issue 9.1), layer config/joint_limits.yaml on top.
arm8r:
  ros__parameters:
    mode: external
    command_topic: /forward_velocity_controller/commands
    # The arm publishes joint_states at 500 Hz: 0.2 s without one (100 missed) is a dead
    # stream, not a late message on a loaded machine.
    state_timeout: 0.2
    # Obstacles come from the `obstacles` topic, which mujoco_arm.py mirrors into MuJoCo
    # (configured ones would be invisible to the simulated arm).
    obstacles: []
    # qp: of the four controllers the one whose commands a torque-limited arm follows
    # without chattering today (tprr switches its avoidance task on and off at the edge
    # of the influence region and saturates the drives for seconds: issue 9.4).
    controller: qp
    # Spelled out although they are the defaults: this file is about them.
    safety_filter: true
    safety_distance: 0.05
    link_radius: -1.0

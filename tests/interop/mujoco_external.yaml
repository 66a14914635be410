# The node in external mode against launch_scripts/mujoco_arm.py (tests/interop/test_mujoco.py).
# Spelled out in full because today's node layers a params file on the study's defaults,
# not the node's (issue 10.3): the speeds below are the node defaults' (config/default.yaml).
arm8r:
  ros__parameters:
    mode: external
    command_topic: /forward_velocity_controller/commands
    state_timeout: 0.3
    rate_hz: 100.0
    controller: tprr
    eps: 0.01
    goal: [3.0, 1.0]
    obstacles: []
    influence_radius: 0.3
    tprr:
      alpha1_mode: constant
      alpha1: 1.0
      alpha2: 1.0
      eps_p: 0.01
      vmin: 0.01
      vmax: 0.5
      lambda_p: 50.0

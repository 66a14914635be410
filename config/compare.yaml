# The comparison's tuning (`arm8r compare`), on top of the study's defaults: physical
# units (dt = 0.05 s, eps = 1 cm, 600 steps = 30 s), the URDF's 1.5 rad/s velocity limits
# and its position limits less 0.05 rad, and one task speed for every controller (0.5 m/s
# far from the goal, then 1/s; APF's ‖q̇‖ = 0.085 rad/s is what moves its tool at a median
# 0.5 m/s, measured). Links are as thick as the URDF's collision boxes (link_radius -1);
# the safety filter is off unless `--filter` says otherwise. How each controller's gains
# were picked: docs/compare.md.
arm8r:
  ros__parameters:
    dt: 0.05
    eps: 0.01
    max_steps: 600
    influence_radius: 0.3
    closest_point: exact
    velocity_limits: true
    velocity_limit: 0.0
    position_limits: true
    position_limit_margin: 0.05
    link_radius: -1.0
    safety_filter: false
    # The node's motion limits (config/default.yaml): the URDF's acceleration limits, no
    # point faster than 1 m/s, the avoidance blended in over 0.1 m, joint-limit hysteresis,
    # "stuck" after 3 s without progress. Commands a real arm could follow.
    max_link_speed: 1.0
    stuck_window: 3.0
    joint_limit_hysteresis: true
    acceleration_limit: 0.31  # rad/s², a joint not listed below
    joint_limits:
      joint1:
        has_acceleration_limits: true
        max_acceleration: 0.31
      joint2:
        has_acceleration_limits: true
        max_acceleration: 0.35
      joint3:
        has_acceleration_limits: true
        max_acceleration: 0.41
      joint4:
        has_acceleration_limits: true
        max_acceleration: 0.5
      joint5:
        has_acceleration_limits: true
        max_acceleration: 0.62
      joint6:
        has_acceleration_limits: true
        max_acceleration: 0.83
      joint7:
        has_acceleration_limits: true
        max_acceleration: 1.2
      joint8:
        has_acceleration_limits: true
        max_acceleration: 2.5
    tprr:
      alpha1_mode: constant
      alpha1: 5.0
      alpha2: 1.0
      eps_p: 0.01
      vmin: 0.01
      vmax: 0.5
      lambda_p: 50.0
      influence_blend: 0.1
    tprr_sr:
      sigma_threshold: 0.05
      lambda_max: 0.05
    apf:
      zeta: 1.0
      eta: 0.01
      alpha: 0.085
      conic_distance: 1.0
      settle_distance: 0.5
    qp:
      gain: 1.0
      max_speed: 0.5
      slack_weight: 1000.0
      damper_gain: 1.0
      safety_distance: 0.05

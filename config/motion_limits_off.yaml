# The node's motion limits switched off, on top of config/compare.yaml: no acceleration
# limit (the URDF's joint_limits cleared), no link-speed cap, no avoidance blend, no
# joint-limit hysteresis, no stuck watch. What the controllers do when they may jump, e.g.
#   arm8r compare --config config/motion_limits_off.yaml --filter both
arm8r:
  ros__parameters:
    acceleration_limit: 0.0
    max_link_speed: 0.0
    stuck_window: 0.0
    joint_limit_hysteresis: false
    tprr: {influence_blend: 0.0}
    joint_limits:
      joint1: {has_acceleration_limits: false}
      joint2: {has_acceleration_limits: false}
      joint3: {has_acceleration_limits: false}
      joint4: {has_acceleration_limits: false}
      joint5: {has_acceleration_limits: false}
      joint6: {has_acceleration_limits: false}
      joint7: {has_acceleration_limits: false}
      joint8: {has_acceleration_limits: false}

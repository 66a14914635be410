# The APF scenario of the study's appendix code (driver.m + APF.m):
# goal (2, 2.5), point obstacle (0.5, 2), zeta = eta = 1, alpha = 0.005, eps = 1e-2,
# sampled closest point (dx = 0.01), dt = 1 s, no limit stages, zero-width links and
# no safety filter (the study's model).
arm8r:
  ros__parameters:
    controller: apf
    dt: 1.0
    eps: 0.01
    max_steps: 5000
    initial_positions: [1.5707963267948966, 1.5707963267948966, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, 0.0]
    goal: [2.0, 2.5]
    obstacles: [0.5, 2.0, 0.0]
    influence_radius: 0.3
    closest_point: sampled
    closest_point_dx: 0.01
    velocity_limits: false
    position_limits: false
    link_radius: 0.0
    safety_filter: false
    apf:
      zeta: 1.0
      eta: 1.0
      alpha: 0.005
      conic_distance: 0.0
      settle_distance: 0.0

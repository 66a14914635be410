# The TPRR scenario of the study's appendix code (driver.m + RRA_TaskPrio.m):
# goal (2, 2.5), point obstacle (-0.5, 2), alpha1 = 10, alpha2 = 1, eps = 1e-2,
# sampled closest point (dx = 0.01), dt = 1 s, no limit stages, zero-width links and
# no safety filter (the study's model).
# With the undamped pseudo-inverse one step here is of order 1e13 rad (see README).
arm8r:
  ros__parameters:
    controller: tprr
    dt: 1.0
    eps: 0.01
    max_steps: 5000
    initial_positions: [1.5707963267948966, 1.5707963267948966, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, 0.0]
    goal: [2.0, 2.5]
    obstacles: [-0.5, 2.0, 0.0]
    influence_radius: 0.3
    closest_point: sampled
    closest_point_dx: 0.01
    velocity_limits: false
    position_limits: false
    link_radius: 0.0
    safety_filter: false
    tprr:
      alpha1_mode: constant
      alpha1: 10.0
      alpha2: 1.0
      eps_p: 0.001
      vmin: 0.001
      vmax: 0.05
      lambda_p: 50.0

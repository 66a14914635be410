# The study's table scenario (Tables 2 and 3): q0 = [90 90 -90 90 -90 90 -90 0] deg,
# goal (3, 1), point obstacle (0.9, 1.8) with a 0.3 region of influence, the study's
# sampled closest point (dx = 0.01), dt = 1 s, and no limit stages, zero-width links and
# no safety filter, as the study ran.
# This file is TPRR trial 1; `arm8r reproduce` runs every trial.
arm8r:
  ros__parameters:
    controller: tprr
    dt: 1.0
    eps: 0.01
    max_steps: 5000
    initial_positions: [1.5707963267948966, 1.5707963267948966, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, 0.0]
    goal: [3.0, 1.0]
    obstacles: [0.9, 1.8, 0.0]
    influence_radius: 0.3
    closest_point: sampled
    closest_point_dx: 0.01
    velocity_limits: false
    position_limits: false
    link_radius: 0.0
    safety_filter: false
    tprr:
      alpha1_mode: distance
      alpha2: 1.0

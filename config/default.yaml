# The node's embedded default scenario (`cargo run --release` with no arguments):
# the study's arm, start pose, goal and obstacle, with physical speeds fast enough to
# watch: the arm starts moving at once and reaches the goal (1 mm) in about 20 s.
# Every controller gets gains in physical units (those of `arm8r compare`), so switching
# `controller` at run time keeps the arm moving at a similar pace.
arm8r:
  ros__parameters:
    controller: qp
    rate_hz: 100.0
    eps: 0.001
    goal: [3.0, 1.0]
    obstacles: [0.9, 1.8, 0.0]
    influence_radius: 0.3
    # Clearance is to the links' surface (link_radius -1: the URDF's 0.05 m boxes), and the
    # safety filter keeps every link safety_distance from every obstacle, whatever the
    # controller commands.
    link_radius: -1.0
    safety_filter: true
    safety_distance: 0.05
    # Commands a real arm can follow: each joint's q̇ changes by at most its acceleration
    # limit · dt per tick, every joint and link leaves room to brake at that rate before a
    # limit or an obstacle, and no point of the arm moves faster than 1 m/s (twice the task
    # speed). The limits are the ones urdf/arm8r.urdf's efforts are sized for (each joint
    # alone accelerates the stretched arm's tool at 2.5 m/s²), in MoveIt's joint_limits.yaml
    # layout; `arm8r urdf --joint-limits` prints them (config/joint_limits.yaml, and a test
    # keeps this section equal to it).
    acceleration_limit: 0.31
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
    max_link_speed: 1.0
    # "stuck" (WARN) after 3 s without progress toward the goal while the joints move.
    stuck_window: 3.0
    # A joint held at its limit is released only when the controller moves it away with
    # some speed: no hold/release alternation from tick to tick.
    joint_limit_hysteresis: true
    tprr:
      alpha1_mode: constant
      alpha1: 1.0
      alpha2: 1.0
      eps_p: 0.01
      vmin: 0.01
      vmax: 0.5
      lambda_p: 50.0
      # Blend the avoidance in over the outer 0.1 m of the 0.3 m influence region, so the
      # commands do not jump as a link crosses its boundary.
      influence_blend: 0.1
    apf:
      zeta: 1.0
      eta: 0.01
      alpha: 0.3
      conic_distance: 1.0
      settle_distance: 0.5
    qp:
      gain: 1.0
      max_speed: 0.5

# The predictive safety filter (docs/safety-filter.md, issue 15) as the comparison runs it,
# on top of config/compare.yaml (or config/default.yaml): a command is sent only if a backup
# within the motion limits (braking, a retreat to rest, or a planned hold-and-move) follows
# it that is certified clear of every obstacle predicted at constant velocity, for up to
# 30 s (the comparison's run). The planning search runs at most once a second (22 ms
# median, up to ~1 s at the comparison's 20 Hz). Not the node's default: on a
# velocity-servoed MuJoCo arm with discs crossing it (tests/interop/test_mujoco_crossing.py)
# the one-step filter of the defaults kept clear while this one, with the search off
# (at 100 Hz a search with a 30 s horizon outlasts a tick), touched, 2-15 mm
# (docs/safety-filter.md, "On a physical arm"). Grow the predictions (e.g.
# safety_prediction_growth: 0.02 m/s) for a noisy tracker.
arm8r:
  ros__parameters:
    safety_filter: true
    safety_horizon: 30.0
    safety_plan_interval: 1.0

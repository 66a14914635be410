# The predictive safety filter (docs/safety-filter.md, issue 15) as the comparison runs it,
# on top of config/compare.yaml (or config/default.yaml): a command is sent only if a backup
# within the motion limits (braking, a retreat to rest, or a planned hold-and-move) follows
# it that is certified clear of every obstacle predicted at constant velocity, for up to
# 30 s (the comparison's run). The planning search runs at most once a second (22 ms
# median, up to ~1 s at the comparison's 20 Hz). The node's defaults (config/default.yaml)
# have the same filter with the search off: at 100 Hz a search with a 30 s horizon takes
# longer than a tick, so there the short list of retreats is all. Grow the predictions
# (e.g. safety_prediction_growth: 0.02 m/s) for a noisy tracker.
arm8r:
  ros__parameters:
    safety_filter: true
    safety_horizon: 30.0
    safety_plan_interval: 1.0

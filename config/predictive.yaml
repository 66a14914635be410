# The predictive safety filter (docs/safety-filter.md, issue 15), on top of
# config/compare.yaml or config/default.yaml: a command is sent only if a backup within
# the motion limits (braking, a retreat to rest, or a planned hold-and-move) follows it that
# is certified clear of every obstacle predicted at constant velocity, for up to 30 s (the
# comparison's run). Off by default: its cost is far above its 100 µs target (2 ms per
# comparison step; its planning search 22 ms median, up to ~1 s, at most once a second).
# For the node at 100 Hz a 30 s horizon makes each planning search take seconds inside the
# control step: add safety_plan_interval: 0 (the short list of retreats only) or shorten
# the horizon; grow the predictions (e.g. safety_prediction_growth: 0.02 m/s) and allow
# for the arm lagging its command (e.g. safety_tracking_margin: 0.01 m).
arm8r:
  ros__parameters:
    safety_filter: true
    safety_horizon: 30.0

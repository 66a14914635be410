# The predictive safety filter (docs/safety-filter.md, issue 15), on top of
# config/compare.yaml or config/default.yaml: a command is sent only if a backup within
# the motion limits (braking, a retreat to rest) follows it that is certified clear of
# every obstacle predicted at constant velocity, for up to 20 s. Off by default: its cost
# is far above its 100 µs target (about 1.5 ms per step against three moving obstacles).
# For the node, grow the predictions (e.g. safety_prediction_growth: 0.02 m/s) and allow
# for the arm lagging its command (e.g. safety_tracking_margin: 0.01 m).
arm8r:
  ros__parameters:
    safety_filter: true
    safety_horizon: 30.0

# Instrumental variables with the known kinematic structure (positions integrate rates).
# Only the 8 rate rows are identified (4 instrument lags); position rows follow the trapezoid rule.
defaults:
  - iv
  - _self_
name: iv_kinematic
iv_lags: 4
kinematic: true

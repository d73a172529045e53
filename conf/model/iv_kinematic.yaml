# Instrumental variables with the known kinematic structure (positions integrate rates).
# Only the 8 rate rows are identified (4 instrument lags); position rows follow the trapezoid rule.
name: iv_kinematic
window: 24000
step: 1
rank: 16
method: iv
ridge: 0.0
p: null
refresh: every_n
every_n: 400
iv_lags: 4
tlsq_rank: null
kinematic: true
stabilize: null
input_lags: [0]
min_history_s: 630   # record kept before the segment: the window plus calibration and margin

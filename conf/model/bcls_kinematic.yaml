# Bias-compensated least squares with the known kinematic structure, stabilised.
# Only the 8 rate rows are identified; spectrum stabilised to 0.9999.
name: bcls_kinematic
window: 24000
step: 1
rank: 16
method: bcls
ridge: 0.0
p: null
refresh: every_n
every_n: 400
iv_lags: 2
tlsq_rank: null
kinematic: true
stabilize: 0.9999
input_lags: [0]
min_history_s: 630   # record kept before the segment: the window plus calibration and margin

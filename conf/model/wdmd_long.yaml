# Plain least-squares DMDc on long noisy windows (naive baseline of the honest protocol).
# Errors in variables: the bias does not shrink with the window (issue 8 prototype).
name: wdmd_long
window: 24000
step: 1
rank: 16
method: ls
ridge: 0.0
p: null
refresh: every_n
every_n: 400
iv_lags: 2
tlsq_rank: null
kinematic: false
stabilize: null
input_lags: [0]
min_history_s: 630   # record kept before the segment: the window plus calibration and margin

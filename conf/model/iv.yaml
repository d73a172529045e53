# Instrumental variables (Soderstrom and Stoica 1983): lagged measurements as instruments.
# Two lags, two-stage least squares; consistent for white sensor noise.
name: iv
window: 24000
step: 1
rank: 16
method: iv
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

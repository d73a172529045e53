# Bias-compensated least squares (Stoica and Soderstrom 1982; Soderstrom 2007, Automatica 43).
# Known sensor covariance R removed from the regressor Gram matrix; spectrum stabilised to 0.9999.
name: bcls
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
kinematic: false
stabilize: 0.9999
input_lags: [0]
min_history_s: 630   # record kept before the segment: the window plus calibration and margin

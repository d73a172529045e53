# Total-least-squares de-biased DMDc (Hemati et al. 2017, TCFD 31) via PyDMD DMDc(tlsq_rank).
# X and X-prime projected onto the dominant 8-dimensional subspace of [X; X-prime] first.
name: tls
window: 24000
step: 1
rank: 16
method: tls
ridge: 0.0
p: null
refresh: every_n
every_n: 400
iv_lags: 2
tlsq_rank: 8
kinematic: false
stabilize: null
input_lags: [0]
min_history_s: 630   # record kept before the segment: the window plus calibration and margin

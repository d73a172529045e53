# Windowed DMD without control: x_(k+1) = A x_k, identified on the same sliding windows as W-DMD
# but with the wave and wind inputs withheld (B = 0). The baseline that shows what the inputs buy.
name: dmd
window: 100
step: 1
rank: 6
method: ls
ridge: 0.0
p: null
refresh: every
every_n: 40
iv_lags: 2
tlsq_rank: null
kinematic: false
stabilize: null
input_lags: [0]
control: false
min_history_s: 0

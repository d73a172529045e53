# Hankel W-DMD (method.md §3): the windows hold the delay-embedded state
# [x_k; x_(k-1)] (32 channels), so the model can carry more oscillations than the 16 channels;
# the filter estimates the embedded state and reports its current block. Rank 8 of 32 (the
# paper's rank 6 of 16 leaves the delayed copies almost no room).
name: hankel
window: 100
step: 1
rank: 8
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
control: true
delays: 2
min_history_s: 0

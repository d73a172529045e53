# DMD with control, one fixed model: (A, B) identified once on the 600 snapshots (15 s) before
# the filter starts and never refreshed - the paper's constant A (16 x 16), B (16 x 2) of
# section 4.1.3, which it shows failing under stochastic wind and waves (claim C7).
name: dmdc
window: 600
step: 1
rank: 6
method: ls
ridge: 0.0
p: null
refresh: never
every_n: 40
iv_lags: 2
tlsq_rank: null
kinematic: false
stabilize: null
input_lags: [0]
control: true
min_history_s: 20

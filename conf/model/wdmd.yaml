# Windowed DMD with control (workbench.models.windowed.WindowConfig), method.md §4-5.
name: wdmd
window: 100       # L, snapshots per window (2.5 s at 40 Hz; L - 1 pairs)
step: 1           # spacing of windows, snapshots
rank: 6           # the paper's rank
method: ls        # ls (least squares, projected) | proctor (DMDc, two SVDs)
ridge: 0.0        # ridge parameter of ls (0: minimum-norm least squares)
p: null           # truncation of Omega for proctor (null: n + m)
refresh: every    # every (paper) | every_n | threshold (method.md §7)
every_n: 40       # refresh interval for every_n, steps
iv_lags: 2        # (noise-robust methods only; see conf/model/iv.yaml)
tlsq_rank: null
kinematic: false  # impose position = integral of rate (workbench.models.robust)
stabilize: null   # pull eigenvalues outside this radius back onto it
input_lags: [0]   # input delays (steps) used as regressors
control: true     # false: plain DMD (no input regressors, B = 0)
delays: 1         # delay embedding depth (conf/model/hankel.yaml)
min_history_s: 0  # extra record before the segment the method needs (beyond case.history_s)

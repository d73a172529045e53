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

# DMD with control, one fixed model: (A, B) identified once on the 600 snapshots (15 s) before
# the filter starts and never refreshed - the paper's constant A (16 x 16), B (16 x 2) of
# section 4.1.3, which it shows failing under stochastic wind and waves (claim C7).
name: dmdc
window: 600
refresh: never
min_history_s: 20

# Plain least-squares DMDc on long noisy windows (naive baseline of the honest protocol).
# Errors in variables: the bias does not shrink with the window. The long-window settings
# (24000 snapshots, rank 16, a new model every 400 steps) that bcls, iv and tls start from.
name: wdmd_long
window: 24000
rank: 16
refresh: every_n
every_n: 400
min_history_s: 630   # record kept before the segment: the window plus calibration and margin

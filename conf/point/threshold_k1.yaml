# @package _global_
# Paper point: threshold-triggered refresh with k = 1 (the sensitivity to k, beside the
# paper's k = 3 of point `threshold`), segment-A samples.
defaults:
  - override /case: segments_a
model:
  refresh: threshold
filter:
  threshold_k: 1.0

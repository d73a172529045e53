# @package _global_
# Paper point: threshold-triggered refresh (k = 3), segment-A samples.
defaults:
  - override /case: segments_a
model:
  refresh: threshold

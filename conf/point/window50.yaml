# @package _global_
# Paper point: window L = 50 snapshots, segment-A samples.
defaults:
  - override /case: segments_a
model:
  window: 50

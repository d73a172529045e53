# @package _global_
# Paper point: rank 6, identified on the filter's own posteriors (causal), segment-A samples.
defaults:
  - override /case: segments_a
  - override /protocol: estimate

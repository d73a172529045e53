# @package _global_
# Paper point: Sage-Husa forgetting factor alpha = 0.1, segment-A samples.
defaults:
  - override /case: segments_a
filter:
  alpha: 0.1

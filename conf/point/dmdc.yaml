# @package _global_
# Paper point: one fixed DMDc model (A, B) for the whole segment (claim C7), segment-A samples.
defaults:
  - override /case: segments_a
  - override /model: dmdc

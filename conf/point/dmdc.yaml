# @package _global_
# Paper point: one fixed DMDc model (A, B) for the whole segment (claim C7), segment-A samples.
defaults:
  - override /model: dmdc
case:
  name: segments_A
  samples: "segments:A"

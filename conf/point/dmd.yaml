# @package _global_
# Paper point: windowed DMD without the inputs (B = 0), segment-A samples.
defaults:
  - override /case: segments_a
  - override /model: dmd

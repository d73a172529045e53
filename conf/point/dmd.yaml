# @package _global_
# Paper point: windowed DMD without the inputs (B = 0), segment-A samples.
defaults:
  - override /model: dmd
case:
  name: segments_A
  samples: "segments:A"

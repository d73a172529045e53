# @package _global_
# Paper point: threshold-triggered refresh (k = 3), segment-A samples.
case:
  name: segments_A
  samples: "segments:A"
model:
  refresh: threshold

# @package _global_
# Paper point: window L = 50 snapshots, segment-A samples.
case:
  name: segments_A
  samples: "segments:A"
model:
  window: 50

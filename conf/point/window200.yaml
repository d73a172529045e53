# @package _global_
# Paper point: window L = 200 snapshots, segment-A samples.
case:
  name: segments_A
  samples: "segments:A"
model:
  window: 200

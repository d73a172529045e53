# @package _global_
# Paper point: Sage-Husa forgetting factor alpha = 0.1, segment-A samples.
case:
  name: segments_A
  samples: "segments:A"
filter:
  alpha: 0.1

# @package _global_
# Paper point: Sage-Husa forgetting factor alpha = 0.02, segment-A samples.
case:
  name: segments_A
  samples: "segments:A"
filter:
  alpha: 0.02

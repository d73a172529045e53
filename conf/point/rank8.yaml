# @package _global_
# Paper point: rank 8 over the whole matrix.
defaults:
  - override /case: matrix
model:
  rank: 8

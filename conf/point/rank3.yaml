# @package _global_
# Paper point: rank 3 over the whole matrix (the paper: diverges, claim C9).
defaults:
  - override /case: matrix
model:
  rank: 3

# @package _global_
# Paper point: rank 4 over the whole matrix (the paper: ok in 80 % of the time, claim C9).
defaults:
  - override /case: matrix
model:
  rank: 4

# @package _global_
# Paper point: the paper's rank 6 over the whole matrix (Tables 3 and 4).
defaults:
  - override /case: matrix
model:
  rank: 6

# @package _global_
# Paper point: rank 6 over the whole matrix, identified on clean states (the paper's apparent,
# optimistic protocol).
defaults:
  - override /case: matrix
  - override /protocol: truth

# The whole DLC matrix: 8 load cases x 4 segments = 32 samples, batched in one job.
defaults:
  - default
  - _self_
name: matrix
samples: all

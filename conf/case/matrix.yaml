# The whole DLC matrix: 8 load cases x 4 segments = 32 samples, batched in one job.
name: matrix
samples: all

# The adaptive preset: the constants of astkf.yaml (the paper's), with adaptive as the primary
# filter (the one reported as "Kalman", smoothed by RTS).
defaults:
  - astkf
  - _self_
primary: adaptive
variants: [kf, adaptive]

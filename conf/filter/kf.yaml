# The kf preset: the constants of astkf.yaml (the paper's), with kf as the primary
# filter (the one reported as "Kalman", smoothed by RTS).
defaults:
  - astkf
  - _self_
primary: kf
variants: [kf, stf, sage_husa, astkf]

# The stf preset: the constants of astkf.yaml (the paper's), with stf as the primary
# filter (the one reported as "Kalman", smoothed by RTS).
defaults:
  - astkf
  - _self_
primary: stf
variants: [kf, stf, sage_husa, astkf]

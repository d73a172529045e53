# The sage_husa preset: the constants of astkf.yaml (the paper's), with sage_husa as the primary
# filter (the one reported as "Kalman", smoothed by RTS).
defaults:
  - astkf
  - _self_
primary: sage_husa
variants: [kf, stf, sage_husa, astkf]

# The adaptive preset: the paper's constants (the defaults, see astkf.yaml), with adaptive as
# the primary filter (the one reported as "Kalman", smoothed by RTS), beside the plain KF.
primary: adaptive
variants: [kf, adaptive]

# The kf preset: the paper's constants (the defaults, see astkf.yaml), with kf as the
# primary filter (the one reported as "Kalman", smoothed by RTS) beside the other three.
primary: kf

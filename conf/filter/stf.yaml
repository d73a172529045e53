# The stf preset: the paper's constants (the defaults, see astkf.yaml), with stf as the
# primary filter (the one reported as "Kalman", smoothed by RTS) beside the other three.
primary: stf

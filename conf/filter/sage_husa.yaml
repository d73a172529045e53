# The sage_husa preset: the paper's constants (the defaults, see astkf.yaml), with sage_husa as the
# primary filter (the one reported as "Kalman", smoothed by RTS) beside the other three.
primary: sage_husa

# Bias-compensated least squares with the known kinematic structure, stabilised.
# Only the 8 rate rows are identified; spectrum stabilised to 0.9999 (bcls.yaml).
defaults:
  - bcls
  - _self_
name: bcls_kinematic
kinematic: true

# Bias-compensated least squares (Stoica and Soderstrom 1982; Soderstrom 2007, Automatica 43).
# Known sensor covariance R removed from the regressor Gram matrix; spectrum stabilised to 0.9999.
# The long windows of wdmd_long.yaml.
defaults:
  - wdmd_long
  - _self_
name: bcls
method: bcls
stabilize: 0.9999

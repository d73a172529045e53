# Instrumental variables (Soderstrom and Stoica 1983): lagged measurements as instruments.
# Two lags (iv_lags), two-stage least squares; consistent for white sensor noise. The long
# windows of wdmd_long.yaml.
defaults:
  - wdmd_long
  - _self_
name: iv
method: iv

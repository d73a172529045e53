# The default search space with the CMA-ES sampler (continuous parameters; the categorical
# refresh and rank are fixed at the paper's every-step refresh and rank 6, as CMA-ES samples
# categorical ones at random).
defaults:
  - default
  - _self_
name: astkf_cmaes
sampler: cmaes
space:
  refresh: null
  threshold_k: null
  rank: null

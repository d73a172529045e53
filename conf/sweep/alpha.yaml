# @package _global_
# Sage-Husa forgetting factor alpha over the paper's range 0.02-0.1 (method.md §6).
sweep_name: alpha
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      filter.alpha: 0.02,0.04,0.06,0.08,0.1

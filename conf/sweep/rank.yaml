# @package _global_
# W-DMD rank: the paper's 3, 4, 6 and 8 (Fig. 18, claim C9) on the configured case.
# `python -m workbench +sweep=rank`; combine with other overrides, e.g.
# `+sweep=rank model.window=50,100,200` (12 jobs) or `+sweep=rank case=matrix`.
sweep_name: rank
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model.rank: 3,4,6,8

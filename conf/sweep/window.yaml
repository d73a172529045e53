# @package _global_
# W-DMD window length L (snapshots; 40 per second): 1.25 s to 10 s around the paper's 100.
sweep_name: window
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      model.window: 50,100,200,400

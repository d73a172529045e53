# @package _global_
# The whole DLC matrix (8 DLCs x 4 segments = 32 samples) at the configured setting: one job
# per DLC (its four segments batched), combined along `sample` into one dataset.
# Combine with a setting sweep, e.g. `+sweep=matrix model.rank=3,4,6,8` (32 jobs).
sweep_name: matrix
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      case.samples: DLC1,DLC2,DLC3,DLC4,DLC5,DLC6,DLC7,DLC8

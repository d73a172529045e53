# @package _global_
# Threshold-triggered model refresh (method.md §7): a new model only when the forecast error
# exceeds mean + k std of its calibration; k from eager (1) to lazy (6). The paper's
# refresh-every-step is the default experiment (model.refresh=every).
sweep_name: threshold
model:
  refresh: threshold
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      filter.threshold_k: 1,2,3,4,6

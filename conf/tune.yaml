# `python -m workbench.tune`: an Optuna study of the filter settings (workbench/tune/).
# The experiment groups are the ones of config.yaml (the trial settings start from them);
# `study` holds the search space, sampler, pruner, objective, trials, storage and the
# train/test split. Several workers on one study:
#   python -m workbench.tune -m worker=range(2) study.storage=journal hydra/launcher=joblib
defaults:
  - data: builtin
  - case: default     # only history_s and segment_s are used; the study picks the samples
  - sensors: default
  - model: wdmd
  - filter: astkf
  - protocol: measurement
  - study: default
  - _self_

worker: 0           # worker index (each trial's sampler seed: study.seed, worker, trial position)

hydra:
  run:
    dir: ${oc.env:WORKBENCH_EXPERIMENTS_DIR,experiments}/studies/${wb_name:${study.name},study.name}/logs/${now:%Y-%m-%d_%H-%M-%S}_${oc.env:WORKBENCH_LAUNCH_ID,0}
  sweep:
    dir: ${oc.env:WORKBENCH_EXPERIMENTS_DIR,experiments}/studies/${wb_name:${study.name},study.name}/logs/${now:%Y-%m-%d_%H-%M-%S}_${oc.env:WORKBENCH_LAUNCH_ID,0}
    subdir: worker=${wb_name:${worker},worker}
  job:
    name: tune  # the log file tune.log (Hydra would name it after tune/__main__.py)
    chdir: false
  job_logging:
    root:
      level: WARNING
    loggers:
      workbench:
        level: INFO

# `python -m workbench.tune`: an Optuna study of the filter settings (workbench/tune/).
# The experiment groups are the ones of config.yaml (the trial settings start from them);
# `study` holds the search space, sampler, pruner, objective, trials, storage and the
# train/test split. Several workers on one study:
#   python -m workbench.tune -m worker=range(2) study.storage=journal hydra/launcher=joblib
defaults:
  - data: builtin
  - schema            # the other groups' keys with the dataclasses' defaults (conf/config.yaml)
  - case: default     # only history_s and segment_s are used; the study picks the samples
  - sensors: default
  - model: wdmd
  - filter: astkf
  - protocol: measurement
  - study: default
  - _self_

worker: 0           # worker index (each trial's sampler seed: study.seed, worker, trial position)

hydra:
  help:
    app_name: python -m workbench.tune
    header: |+
      python -m workbench.tune: an Optuna study of the filter settings (SQLite storage under
      experiments/studies/<study.name>/; resumes where it stopped). Trials run on the study's
      training samples; the best settings are checked on its test samples and exported
      (trials.nc, summary.json, filter=tuned_<study.name>).

      Examples:
        python -m workbench.tune study.n_trials=40
        python -m workbench.tune data=openfast data.dir=../shared/data/openfast-iea15 study.name=astkf_openfast
        python -m workbench.tune -m worker=range(2) study.storage=journal hydra/launcher=joblib
    footer: |-
      Docs: docs/tuning.md. Bad input: one sentence on stderr and exit code 2.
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

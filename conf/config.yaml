# The default experiment of `python -m workbench`.
# Config groups mirror the code: data (workbench.data.sources), case (the DLC matrix),
# sensors (workbench.data.SensorModel), model (workbench.models.windowed.WindowConfig), filter
# (workbench.filters.FilterSettings), protocol (workbench.estimate); sweep/ holds ready-made
# multiruns (`python -m workbench +sweep=rank`).
# The keys are the dataclasses' field names and their defaults are written once, in the
# dataclasses: `schema` (workbench.config.schema, composed before the groups) holds every key
# with its default, and the group options keep only what differs. Two blocks come from the schema alone:
#   baseline:    the physics and naive baselines (workbench.baselines.BaselineSettings: physics,
#                oracle, input_uncertainty, warmup_s, bias_std, naive, kinematic_q,
#                random_walk_q, lowpass_hz)
#   experiment:  the rest of workbench.estimate.EstimationConfig under its field names
#                (q0_noise_correction, horizons_s, forecast_stride_s, diagnostics)
# `python -m workbench --cfg job` lists every key with its value.
defaults:
  - data: builtin   # (no dataclass: read by workbench.config.source_from_cfg)
  - schema          # every other group's keys with the dataclasses' defaults
  - case: default
  - sensors: default
  - model: wdmd
  - filter: astkf
  - protocol: measurement
  - _self_

job: estimate     # estimate (the filters over case.samples) | analysis (the paper's single-window
                  # analyses of DLC1/DLC2 for the report: workbench.analysis; +point=figures).
                  # The analyses are the paper's, at its settings (sigma = 0.5, its windows);
                  # of the groups they read data and model.rank only, the rank window below
                  # every group
analysis:         # the paper analysis job (job=analysis; +point=figures)
  rank_window: DLC2@1600-1700  # Figs. 18-19: W-DMD + the primary at ranks 3/4/6 on this window
                               # (GROUP@T0-T1, the paper's DLC2 1600-1700 s; null = skip)
  rank_seeds: 5   # sensor-noise realisations per rank (C9's interval over seeds)
save: true        # write result.nc and run.json into the job directory (and the job store)
resume: true      # serve a job whose identical config (hash) finished before from the store
series: auto      # time series kept: auto (all for <= 4 samples, else S1, S5, S6, or the first
                  # three samples where a job has none of them), all, none, [ids]
sweep_name: adhoc # name of the sweep folder (sweep files set it)

hydra:
  help:
    app_name: python -m workbench
    header: |+
      python -m workbench: one state-estimation experiment (W-DMD + the Kalman filter family) on
      the configured samples, or a sweep of them (-m / +sweep=...). Prints the results table and
      writes result.nc and run.json under experiments/runs/ (sweeps: experiments/sweeps/).

      Examples:
        python -m workbench case.samples=S26 filter=kf model.rank=8
        python -m workbench data=openfast data.dir=../shared/data/openfast-iea15 case.samples=S2
        python -m workbench +sweep=rank        (ranks 3/4/6/8; also window, alpha, threshold, matrix, paper)
      Settings are Hydra overrides, key=value; the groups and every key are listed below.
    footer: |-
      Docs: README.md and docs/ (docs/experiments.md for configs and sweeps). Bad input: one
      sentence on stderr and exit code 2; WORKBENCH_DEBUG=1 shows the traceback.
  searchpath:  # tuned configs written by `python -m workbench.tune` (filter=tuned_<study>)
    - file://${oc.env:WORKBENCH_EXPERIMENTS_DIR,experiments}/studies/conf
  run:
    dir: ${oc.env:WORKBENCH_EXPERIMENTS_DIR,experiments}/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${oc.env:WORKBENCH_LAUNCH_ID,0}
  sweep:
    # one folder per launch: the time stamp plus a per-launch id (no collisions)
    dir: ${oc.env:WORKBENCH_EXPERIMENTS_DIR,experiments}/sweeps/${wb_name:${sweep_name},sweep_name}/${now:%Y-%m-%d_%H-%M-%S}_${oc.env:WORKBENCH_LAUNCH_ID,0}
    subdir: ${hydra.job.num}_${wb_path:${hydra.job.override_dirname}}
  job:
    chdir: false
    config:
      override_dirname:
        kv_sep: "="
        item_sep: ","
        exclude_keys: [sweep, data.dir, hydra.launcher.n_jobs, save, resume]
  callbacks:
    collect:
      _target_: workbench.hydra_callbacks.CollectResults
  job_logging:
    root:
      level: WARNING    # third-party chatter (PyDMD logs every fit at INFO on the root logger)
    loggers:
      workbench:
        level: INFO

# The default experiment of `python -m workbench`.
# Config groups mirror the code: data (workbench.data.sources), case (the DLC matrix),
# sensors (workbench.data.sensors), model (workbench.models.windowed), filter
# (workbench.filters), protocol (workbench.estimate).
defaults:
  - data: builtin
  - case: default
  - sensors: default
  - model: wdmd
  - filter: astkf
  - protocol: measurement
  - _self_

save: true        # write the result dataset (estimate.nc) into the run directory

hydra:
  run:
    dir: ${oc.env:WORKBENCH_EXPERIMENTS_DIR,experiments}/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
  job_logging:
    root:
      level: WARNING    # third-party chatter (PyDMD logs every fit at INFO on the root logger)
    loggers:
      workbench:
        level: INFO

# The default experiment of `python -m workbench`.
# Config groups mirror the code: data (workbench.data.sources), case (the DLC matrix),
# sensors (workbench.data.sensors).
defaults:
  - data: builtin
  - case: default
  - sensors: default
  - _self_

hydra:
  run:
    dir: ${oc.env:WORKBENCH_EXPERIMENTS_DIR,experiments}/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
  job_logging:
    loggers:
      numexpr:
        level: WARNING

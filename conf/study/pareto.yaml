# Two objectives: RMSE against the number of model refreshes (refresh every step, or only when
# the forecast-error threshold fires); the Pareto front is exported and plotted.
defaults:
  - default
  - _self_
name: astkf_pareto
objective: rmse+refresh
pruner: none
space:
  refresh: {key: model.refresh, type: categorical, choices: [every, every_n, threshold]}
  every_n: {key: model.every_n, type: int, low: 5, high: 200, log: true, when: {model.refresh: every_n}}

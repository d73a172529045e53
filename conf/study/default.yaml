# The default study: the ASTKF settings the paper chose by hand, tuned on segments A and B of
# every DLC (16 samples) and evaluated on the held-out segments C and D.
name: astkf_default
objective: rmse        # rmse (overall RMSE, 8 displacement channels, mean over the samples);
                       # rmse+refresh or rmse+time: two objectives, Pareto front exported
n_trials: 40           # total over restarts and workers (a restart continues the count);
                       # trial 0 of a new study is the defaults (the config's values)
timeout_s: null        # stop this worker after so many seconds (null: no limit)
seed: 0                # sampler seed (>= 0); re-seeded before every trial from (seed,
                       # worker, trial position): a killed study resumes reproducibly
sampler: tpe           # tpe (default) | cmaes | random
n_startup_trials: 10   # random trials before TPE/CMA-ES model the space
pruner: median         # median | none (pruning is off for two objectives)
pruner_warmup_steps: 4 # samples evaluated before a trial can be pruned
storage: sqlite        # sqlite (experiments/studies/<name>/study.db) | journal (several
                       # processes: study.journal) | an explicit URL (sqlite:///..., etc.)
train: segments:AB     # samples the objective is computed on
test: segments:CD      # held-out samples the best trial (and the defaults) are evaluated on
chunk: 2               # samples per batch (an intermediate value after each, for pruning)
plots: true            # Optuna's matplotlib figures as PNG beside the export
# search space: name -> {key: config path, type: float|int|categorical, low, high, log,
# choices, when: {config path: value}}; defaults are the config's values (the paper's)
space:
  alpha: {key: filter.alpha, type: float, low: 0.02, high: 0.1}
  rho: {key: filter.rho, type: float, low: 0.8, high: 1.0}
  beta: {key: filter.beta, type: float, low: 1.0, high: 3.0}
  q0_scale: {key: filter.q0_scale, type: float, low: 0.1, high: 10.0, log: true}
  r0_scale: {key: filter.r0_scale, type: float, low: 0.5, high: 2.0, log: true}
  refresh: {key: model.refresh, type: categorical, choices: [every, threshold]}
  threshold_k: {key: filter.threshold_k, type: float, low: 1.0, high: 6.0, when: {model.refresh: threshold}}
  window: {key: model.window, type: int, low: 50, high: 400, log: true}
  rank: {key: model.rank, type: categorical, choices: [3, 4, 6, 8]}

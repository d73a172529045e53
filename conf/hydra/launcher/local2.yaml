# Two local worker processes (joblib): `hydra/launcher=local2`; same as
# `hydra/launcher=joblib hydra.launcher.n_jobs=2`.
defaults:
  - joblib

n_jobs: 2

# @package _global_
# Paper point: the single-window analyses of the paper's figures 5-17 and Table 2 (DMD and FFT
# frequency identification, singular values, constant (A, B), forecasts, the fixed model under
# stochastic conditions, natural periods) on the DLC1 and DLC2 records (workbench.analysis).
# The sweep's collector writes it as analysis.nc beside results.nc.
job: analysis

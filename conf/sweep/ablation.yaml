# @package _global_
# Ablation of the filter: KF, STF (fading factor only), Sage-Husa (adaptive Q only), ASTKF
# (both) and the RTS smoother of the KF run side by side in every job (the `estimator`
# dimension of the results, beside the measurement and the DMD prior), over the whole matrix
# under the causal measurement and the optimistic truth protocols (16 jobs).
sweep_name: ablation
filter:
  variants: [kf, stf, sage_husa, astkf]
  smoother: true
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      protocol: measurement,truth
      case.samples: DLC1,DLC2,DLC3,DLC4,DLC5,DLC6,DLC7,DLC8

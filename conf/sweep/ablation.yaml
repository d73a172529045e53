# @package _global_
# Ablation of the filter: KF, STF (fading factor only), Sage-Husa (adaptive Q only), ASTKF
# (both), the adaptive filter (noise scales by recursive ML) and the RTS smoother of the
# primary run side by side in every job (the `estimator` dimension of the results, beside the
# measurement, the DMD prior, the physics and the naive baselines), over the whole matrix
# under the causal measurement, the optimistic truth and the offline (commissioned model)
# protocols (24 jobs). On the OpenFAST records:
#   python -m workbench +sweep=ablation data=openfast data.dir=../shared/data/openfast-iea15
sweep_name: ablation
filter:
  variants: [kf, stf, sage_husa, astkf, adaptive]
  smoother: true
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      protocol: measurement,truth,offline
      case.samples: DLC1,DLC2,DLC3,DLC4,DLC5,DLC6,DLC7,DLC8

# @package _global_
# Everything the reference report (python -m workbench.report) needs, as named points
# (conf/point/): the paper's ranks 3/4/6/8 and the truth-protocol rank 6 over the whole matrix
# (Tables 3-4, Figs. 18-19, claims C9-C11), and on the eight segment-A samples the estimate
# protocol, windows of 50 and 200, alpha at both ends of 0.02-0.1, the threshold refresh and
# the threshold k of 1, 2, 4 and 6, and the fixed-model DMDc and input-free DMD baselines. Every
# point runs the four filters of the paper, the adaptive filter and RTS (and the baselines).
# The point `figures` is no estimation: the paper's single-window analyses (analysis.nc).
sweep_name: paper
filter:
  variants: [kf, stf, sage_husa, astkf, adaptive]
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      +point: figures,rank3,rank4,rank6,rank8,truth,estimate,window50,window200,alpha002,alpha010,threshold,threshold_k1,threshold_k2,threshold_k4,threshold_k6,dmdc,dmd

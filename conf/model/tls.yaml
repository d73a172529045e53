# Total-least-squares de-biased DMDc (Hemati et al. 2017, TCFD 31) via PyDMD DMDc(tlsq_rank).
# X and X-prime projected onto the dominant 8-dimensional subspace of [X; X-prime] first. The
# long windows of wdmd_long.yaml.
defaults:
  - wdmd_long
  - _self_
name: tls
method: tls
tlsq_rank: 8

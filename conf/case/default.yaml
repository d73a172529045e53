# One sample of the DLC matrix (S1..S32); S5 is DLC2 segment A (1685-1725 s).
# case.history_s (seconds of the record kept before the analysis segment) and case.segment_s
# (its length: the paper's 40 s; shorter for quick looks) are EstimationConfig fields with their
# defaults there.
name: sample
samples: S5       # a sample id, a DLC name (its 4 segments), all, or a list of these

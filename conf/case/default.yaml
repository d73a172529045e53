# One sample of the DLC matrix (S1..S32); S5 is DLC2 segment A (1685-1725 s).
name: sample
samples: S5       # a sample id, a DLC name (its 4 segments), all, or a list of these
history_s: 20.0   # seconds of the record kept before the 40 s analysis segment
segment_s: 40.0   # analysis segment length from its start (the paper's 40 s; shorter: quick looks)

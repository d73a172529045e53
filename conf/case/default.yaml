# One sample of the DLC matrix (S1..S32); S5 is DLC2 segment A (1685-1725 s).
sample: S5
history_s: 20.0   # seconds of the record kept before the 40 s analysis segment

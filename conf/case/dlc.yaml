# The four 40 s segments (A-D) of one load case: `case=dlc case.samples=DLC5`.
name: dlc
samples: DLC2
history_s: 20.0
segment_s: 40.0

# The four 40 s segments (A-D) of one load case: `case=dlc case.samples=DLC5`.
name: dlc
samples: DLC2

# Windowed DMD without control: x_(k+1) = A x_k, identified on the same sliding windows as W-DMD
# but with the wave and wind inputs withheld (B = 0). The baseline that shows what the inputs buy.
name: dmd
control: false

# Hankel W-DMD (method.md §3): the windows hold the delay-embedded state
# [x_k; x_(k-1)] (32 channels), so the model can carry more oscillations than the 16 channels;
# the filter estimates the embedded state and reports its current block. Rank 8 of 32 (the
# paper's rank 6 of 16 leaves the delayed copies almost no room).
name: hankel
rank: 8
delays: 2

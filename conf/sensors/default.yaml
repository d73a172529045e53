# Gaussian sensor noise on every state (H = I), sigma = 0.5 in normalized units (the paper's).
noise: 0.5
units: normalized        # or physical (then give physical_sigma per state)
physical_sigma: null
layout: null             # list of measured states; null = all 16
dropout_rate: 0.0
dropout_mean_s: 1.0
outlier_rate: 0.0
outlier_sigma: 10.0
seed: null               # null = 10000 + sample number

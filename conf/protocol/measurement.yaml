# Identification source of the W-DMD models (workbench.estimate).
# measurement: the noisy sensor data, causal - only what a real digital twin has (default).
identify_on: measurement

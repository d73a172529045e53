# Identification source of the W-DMD models (workbench.estimate): protocol.identify_on, the
# one setting of what the windows are built from (EstimationConfig.protocol).
# measurement: the noisy sensor data, causal - only what a real digital twin has (the default).

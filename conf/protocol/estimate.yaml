# Identification source of the W-DMD models (workbench.estimate).
# estimate: the filter's own posteriors, bootstrapped online (causal).
identify_on: estimate

# Identification source of the W-DMD models (workbench.estimate).
# truth: the clean simulation states - the paper's apparent protocol; OPTIMISTIC (labelled so).
identify_on: truth

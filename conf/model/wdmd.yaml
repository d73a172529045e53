# Windowed DMD with control (workbench.models.windowed.WindowConfig), method.md §4-5: the
# paper's L = 100 snapshots per window (2.5 s at 40 Hz), rank 6, least squares, a new model at
# every step. Every key of the model group is a WindowConfig field with its default there
# (`python -m workbench --cfg job` lists them); this option is the defaults.
name: wdmd

# Kalman filter variants (workbench.filters.FilterSettings), method.md §6-7. `variants` is the
# comparison set: exactly these run, side by side (batched), each with its estimate and its own
# prior column (<name>_prior); `primary` (which runs even if not listed) is the one reported as
# "Kalman", its prior is "dmd_prior", and the RTS smoother smooths it. `filter.variants=[kf]`
# runs the plain KF alone. The constants (rho, beta, lambda_max, alpha, ..., the adaptive
# filter's scale_*) apply to every variant; the variants differ only in their switches (kf:
# none, stf: fading factor, sage_husa: adaptive Q, astkf: both; the presets of
# workbench.filters.PRESETS). The group's other keys are EstimationConfig fields (smoother,
# coordinates, q0_scale, r0_scale). Every default is the dataclasses' (the paper's constants;
# `python -m workbench --cfg job` lists them): this option, ASTKF primary beside the other three,
# is the defaults.

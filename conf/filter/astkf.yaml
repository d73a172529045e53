# Kalman filter variants (workbench.filters.FilterSettings), method.md §6-7. `variants` is the
# comparison set: exactly these run, side by side (batched), each with its estimate and its own
# prior column (<name>_prior); `primary` (which runs even if not listed) is the one reported as
# "Kalman", its prior is "dmd_prior", and the RTS smoother smooths it. `filter.variants=[kf]`
# runs the plain KF alone. The constants below apply to every variant; the variants differ
# only in their switches (kf: none, stf: fading factor, sage_husa: adaptive Q, astkf: both).
primary: astkf
variants: [kf, stf, sage_husa, astkf]
rho: 0.95           # forgetting factor of the innovation covariance V_k, (0, 1]
beta: 1.0           # weakening factor, >= 1
lambda_max: 10.0    # cap of the fading factor
alpha: 0.05         # Sage-Husa forgetting factor, paper range 0.02-0.1
weight: constant    # constant (paper) | classical (d_k)
q_form: paper       # paper | consistent
adapt_r: false      # Sage-Husa R adaptation (ablation only; R is known)
psd_estimators: false
eps: 1.0e-6         # relative eigenvalue floor of the PSD safeguard
threshold_k: 3.0    # refresh threshold = mean + k std of the calibration forecast errors
horizon_s: 1.0
average_s: 2.0
calibration_s: 10.0
# the adaptive filter (noise scales by recursive maximum likelihood; workbench.filters.scales)
scale_alpha: 0.0025 # step weight: memory 1/alpha = 400 steps (10 s)
scale_min: 1.0      # s_q, s_r never below the nominal Q_0 (residuals) and R_0 (sensor noise)
scale_max: 50.0
scale_prior: 0.3    # std of the Gaussian prior on log s_q, log s_r (.inf: plain ML)
scale_r: true       # estimate s_r as well as s_q
smoother: true      # add the RTS smoother of the primary filter (offline: uses future data)
coordinates: full   # full (16 x 16, A = U^ A~ U^T) | reduced (z = U^T x, carried over at refreshes)
q0_scale: 1.0       # multiplier of the initial Q (residual covariance of the first model)
r0_scale: 1.0       # multiplier of R (the known sensor noise; != 1 mis-states it)

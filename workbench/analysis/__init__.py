"""The paper's single-window analyses (Figures 5-12 and 14-17, Table 2, claims C1-C8), stored.

The report (:mod:`workbench.report`) draws every figure from stored netCDF results and never
simulates or identifies anything itself. The filter results come from the estimation jobs of a
sweep; this module computes the rest — the analyses the paper illustrates on one window of the
DLC1 (regular wave, steady wind) and DLC2 (irregular wave, turbulent wind) records — as one
self-describing :class:`xarray.Dataset`. ``python -m workbench +point=figures`` (part of
``+sweep=paper``) runs it as a job; the sweep's collector writes it as ``analysis.nc`` beside
``results.nc``.

Protocol (recorded in the attributes): the single-window identifications of Figures 7-12 and
15-17 use the *clean* simulated states, each window z-scored by its own mean and standard
deviation (the paper's apparent protocol for these illustrations; the estimation jobs use the
noisy measurements). Windows are the paper's where it states them (C1: DLC1 1685-1700 s; Fig. 8:
1600-1700 s; Fig. 14: Welch over 200-1800 s; Figs. 12, 17: 600 training steps); where it does
not, the choice is an :class:`AnalysisConfig` default and is written into the dataset.

Contents (dimension ``dlc`` = DLC1, DLC2 where both are analysed):

* ``wind_hub(t_wind)`` DLC2 hub-height wind over the record, 4 Hz; ``shear_speed(height)`` the
  power-law mean profile (Fig. 5).
* ``response(dlc, t_resp, channel)`` the eight displacement channels over 1650-1750 s (Fig. 6).
* ``stat_mean``/``stat_std(dlc, span, channel)`` over 0-1800 s and 200-1800 s (Table 2).
* ``dmd_eig_re``/``dmd_eig_im``/``dmd_omega``/``dmd_amp_heave(dlc, mode)``, full-rank DMD of
  the 16 states (DLC1: over the frequency window; DLC2: over the Welch window, as C3 compares
  them); ``dmd_freq_heave(dlc)`` its dominant heave frequency (Figs. 7, 15; C2-C4).
* ``fft_amp(dlc, f_fft)`` and ``fft_peak(dlc)`` (Fig. 8); ``welch_psd(dlc, f_welch)`` and
  ``welch_peak(dlc)`` (Fig. 14).
* ``sv(dlc, sv_index)`` and ``sv_energy(dlc, sv_index)`` over the SVD window (Fig. 9; C1).
* ``A(row, col)``, ``B(row, input)`` of the rank-r DMDc of DLC1 over the ROM window (Fig. 10).
* ``rom_truth``/``rom_pred(t_rom, channel)``, ``rom_rel_err(channel)`` (error relative to the
  channel's variation) and ``rom_rel_err_value(channel)`` (relative to its value) (Fig. 11; C5).
* ``kf_meas``/``kf_est(t_rom, channel)``: the paper's Fig. 13 / C6 set-up, a plain KF on that
  constant (A, B) with H = I over the same window, the states measured with white noise of
  sigma = 0.5 (normalized units; noise seed ``kf_seed``), Q the fit's residual covariance,
  R = 0.25 I; normalized units like ``rom_*`` divided by their std (``kf_truth``).
* ``fc_truth``/``fc_pred(dlc, fc_step, channel)``: rank-r DMD of the first 600 snapshots,
  reconstructed over them and forecast from the last; ``fc_rel_err(dlc, fc_horizon, channel)``
  (Figs. 12, 17; C8).
* ``fixed_truth``/``fixed_pred(t_fixed, channel)``, ``fixed_corr(fixed_span)`` (Fig. 16; C7).
* ``natural_period``/``natural_target_lo``/``natural_target_hi``/``natural_damping(dof)``
  (built-in simulator only; NaN for OpenFAST records).

Modules: :mod:`~workbench.analysis.config` (:class:`AnalysisConfig`, :data:`KIND`),
:mod:`~workbench.analysis.numerics` (windows, z-scores, spectra, the DMD forecast and the
constant-model KF), :mod:`~workbench.analysis.figures` (one function per figure group, each
returning its coordinates and variables) and :mod:`~workbench.analysis.paper`
(:func:`paper_analysis`, composing them into the dataset).
"""

from workbench.analysis.config import KIND, AnalysisConfig
from workbench.analysis.paper import paper_analysis

__all__ = ["KIND", "AnalysisConfig", "paper_analysis"]

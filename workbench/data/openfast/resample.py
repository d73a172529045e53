"""The exact 40 Hz time grid of a record and the resampling of file channels onto it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Literal

import numpy as np
from scipy.interpolate import CubicSpline

from workbench.data import schema
from workbench.errors import DataError

#: How a file reaches the 40 Hz grid: at 40 Hz already, spline upsampling, polyphase or
#: low-pass-and-spline downsampling.
ResampleKind = Literal["none", "spline", "poly", "filter"]


@dataclass(frozen=True)
class TimeGrid:
    """A file's nominal time grid, the record's exact 40 Hz grid and how one maps to the other.

    Parameters
    ----------
    t_file : numpy.ndarray
        Nominal (uniform) file times t0 + k * dt_file (the output grid when ``kind="none"``).
    t_out : numpy.ndarray
        The exact 40 Hz output grid.
    dt_file : float
        Nominal file step, s.
    dt_raw : float
        Mean step of the file's time column, s.
    snap : float
        Largest |file time - nominal time|, s.
    kind : {"none", "spline", "poly", "filter"}
        The resampling (:func:`resample`).
    up, down : int
        Polyphase factors (1 otherwise).
    """

    t_file: np.ndarray  # nominal (uniform) file times
    t_out: np.ndarray  # exact 40 Hz output grid
    dt_file: float  # nominal file step
    dt_raw: float  # mean step of the file's time column
    snap: float  # largest |file time - nominal time|
    kind: ResampleKind
    up: int = 1
    down: int = 1

    @property
    def method(self) -> str:
        """The resampling in words (the record's ``resample_method`` attribute)."""
        dt = f"{self.dt_file:.10g} s"
        if self.kind == "none":
            return (
                "none: the file is at 40 Hz; time snapped to the exact grid t0 + k*0.025 s "
                f"(largest correction {self.snap:.3g} s)"
            )
        if self.kind == "spline":
            return (
                f"upsampled from {dt} to 0.025 s by cubic spline interpolation "
                "(scipy.interpolate.CubicSpline, not-a-knot) onto the exact grid t0 + k*0.025 s"
            )
        if self.kind == "poly":
            return (
                f"downsampled from {dt} to 0.025 s by polyphase anti-aliasing resampling "
                f"(scipy.signal.resample_poly, up={self.up}, down={self.down}, Kaiser window "
                "beta=5, padtype='line')"
            )
        return (
            f"downsampled from {dt} to 0.025 s: zero-phase 8th-order Butterworth anti-aliasing "
            "low-pass at 16 Hz (scipy.signal.sosfiltfilt), then cubic spline interpolation "
            "(scipy.interpolate.CubicSpline, not-a-knot)"
        )


def time_grid(p: Path, t: np.ndarray) -> TimeGrid:
    """The nominal grid of a file's time column and the 40 Hz grid of its record.

    Parameters
    ----------
    p : Path
        The file (for messages).
    t : numpy.ndarray
        The file's time column, s.

    Returns
    -------
    TimeGrid
        The step is recovered as a simple fraction when within 1e-6 of one (the float32 step
        0.10000000149 of FAST v7 files is 0.1 s); t0 is snapped to a multiple of 0.025 s
        when within 1 us of one.

    Raises
    ------
    DataError
        For fewer than 2 samples, a non-finite time, time not strictly increasing, or a step
        not uniform (off a uniform grid by more than 1 % of the step).
    """
    n = t.size
    if n < 2:
        raise DataError(f"the file {p} has {n} sample(s); expected a time series.")
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.argmax(bad))
        raise DataError(
            f"the file {p} has a non-finite time value at sample {i}; expected finite times."
        )
    d = np.diff(t)
    if not np.all(d > 0):
        i = int(np.argmax(d <= 0))
        raise DataError(
            f"the file {p} has a time vector that is not increasing at t = {t[i + 1]:.6g} s "
            f"(sample {i + 1}, after t = {t[i]:.6g} s); expected strictly increasing time."
        )
    dt_raw = float((t[-1] - t[0]) / (n - 1))
    nominal = float(Fraction(dt_raw).limit_denominator(10_000))
    dt_file = nominal if abs(nominal - dt_raw) <= 1e-6 * dt_raw else dt_raw
    t_file = t[0] + np.arange(n) * dt_file
    snap = float(np.abs(t - t_file).max())
    if snap > 0.01 * dt_file:
        raise DataError(
            f"the file {p} has a non-uniform time step (steps between {d.min():.6g} and "
            f"{d.max():.6g} s, up to {snap:.3g} s off a uniform grid); expected a uniform step."
        )
    k0 = round(float(t[0]) * schema.FS_HZ)
    snapped = abs(float(t[0]) - k0 * schema.DT) <= 1e-6
    ratio = dt_file / schema.DT
    kind: ResampleKind
    up = down = 1
    if abs(ratio - 1.0) <= 1e-6:
        kind, n_out = "none", n
    else:
        span = float(t_file[-1] - (k0 * schema.DT if snapped else t[0]))
        n_out = int(math.floor(span / schema.DT + 1e-6)) + 1
        if ratio > 1.0:
            kind = "spline"
        else:
            frac = Fraction(ratio).limit_denominator(1000)
            exact = abs(float(frac) - ratio) <= 1e-9 * ratio
            if exact and frac.numerator <= 100:
                kind, up, down = "poly", frac.numerator, frac.denominator
            else:
                kind = "filter"
    j = np.arange(n_out)
    t_out = (k0 + j) / schema.FS_HZ if snapped else float(t[0]) + j * schema.DT
    if kind == "none":  # the output time replaces the file's: report the largest correction
        t_file, snap = t_out, float(np.abs(t - t_out).max())
    return TimeGrid(t_file, t_out, dt_file, dt_raw, snap, kind, up, down)


def resample(grid: TimeGrid, x: np.ndarray) -> np.ndarray:
    """Resample the columns of ``x`` (file samples) onto ``grid.t_out``.

    Parameters
    ----------
    grid : TimeGrid
        From :func:`time_grid`.
    x : numpy.ndarray
        (n_file, k) channels at the file's samples.

    Returns
    -------
    numpy.ndarray
        (n_out, k): ``x`` itself for a 40 Hz file; a not-a-knot cubic spline for a coarser
        one; ``scipy.signal.resample_poly`` for a finer one with a simple step ratio, else a
        zero-phase 8th-order Butterworth low-pass at 16 Hz and the spline.
    """
    if grid.kind == "none":
        return x
    from scipy.signal import butter, resample_poly, sosfiltfilt  # ~0.85 s import: only when used

    t_eval = np.clip(grid.t_out, grid.t_file[0], grid.t_file[-1])
    if grid.kind == "spline":
        return CubicSpline(grid.t_file, x, axis=0, bc_type="not-a-knot")(t_eval)
    if grid.kind == "poly":
        y = resample_poly(x, grid.up, grid.down, axis=0, padtype="line")
        return y[: grid.t_out.size]
    nyq_file = 0.5 / grid.dt_file
    sos = butter(8, 0.8 * 0.5 * schema.FS_HZ / nyq_file, output="sos")
    xf = sosfiltfilt(sos, x, axis=0)
    return CubicSpline(grid.t_file, xf, axis=0, bc_type="not-a-knot")(t_eval)

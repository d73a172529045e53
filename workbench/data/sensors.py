"""Sensor model (noise, layout, dropouts, outliers) and the per-channel scaler of method.md §1.

Noise: each measured state gets independent Gaussian noise. In ``normalized`` units the noise
std of channel j is ``noise * std(truth_j)`` over the sample's analysis segment (the paper's
sigma = 0.5); in ``physical`` units it is given per channel in the channel's unit. With the
scaler fitted on the noisy measurements of the segment (:class:`Scaler`), normalized noise 0.5
gives the paper's "Measure" RMSE 0.5/sqrt(1.25) = 0.447 and R = 0.2 I.

A sensor layout selects which states are measured; unmeasured states have no ``_meas``
variable (the filter estimates them). Dropouts are runs of NaN (Poisson-placed, exponential
lengths); outliers are isolated samples shifted by ``outlier_sigma`` noise stds. Everything is
seeded; the seed and settings are recorded on the dataset.

A flat channel (std at most 1e-9 of its mean's magnitude, e.g. a sensor stuck at 0.1, whose
std is about 1e-17 rather than 0) cannot be scaled: :meth:`Scaler.fit` refuses it. Stuck
stretches inside a record are found by :mod:`workbench.data.checks`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from workbench.data.checks import check_flat
from workbench.data.schema import STATES, long_name, measurement_name, units
from workbench.errors import ConfigError, close_matches


@dataclass(frozen=True)
class SensorModel:
    """Noisy sensors on the states.

    Parameters
    ----------
    noise : float
        Relative noise std in ``normalized`` units (default 0.5, the paper's).
    units : {"normalized", "physical"}
        How the noise level is given.
    physical_sigma : mapping of str to float, optional
        Noise std per state in physical units (``units="physical"``); states not listed get
        no noise.
    layout : sequence of str, optional
        The measured states (default: all 16, H = I).
    dropout_rate : float
        Expected fraction of samples lost in NaN runs, per channel (0 = none).
    dropout_mean_s : float
        Mean length of a dropout run, s.
    outlier_rate : float
        Probability per sample and channel of an outlier.
    outlier_sigma : float
        Outlier size in noise standard deviations.
    seed : int, optional
        Seed of the noise; by default derived from the sample (10000 + sample number).
    """

    noise: float = 0.5
    units: str = "normalized"
    physical_sigma: Mapping[str, float] | None = None
    layout: Sequence[str] | None = None
    dropout_rate: float = 0.0
    dropout_mean_s: float = 1.0
    outlier_rate: float = 0.0
    outlier_sigma: float = 10.0
    seed: int | None = None

    def __post_init__(self) -> None:
        if self.units not in ("normalized", "physical"):
            raise ConfigError(
                f"sensor units must be 'normalized' or 'physical', got {self.units!r}."
            )
        if not (self.noise >= 0 and np.isfinite(self.noise)):
            raise ConfigError(f"sensor noise must be a non-negative number, got {self.noise!r}.")
        if self.units == "physical" and not self.physical_sigma:
            raise ConfigError("physical sensor units need physical_sigma (noise std per state).")
        for name in list(self.layout or []) + list(self.physical_sigma or {}):
            if name not in STATES:
                raise ConfigError(
                    f"unknown state {name!r} in the sensor model"
                    f"{close_matches(name, STATES)}; expected one of the 16 states."
                )
        for label, v in (("dropout_rate", self.dropout_rate), ("outlier_rate", self.outlier_rate)):
            if not (0 <= v < 1):
                raise ConfigError(f"{label} must be in [0, 1), got {v!r}.")
        if self.dropout_mean_s <= 0:
            raise ConfigError(f"dropout_mean_s must be positive, got {self.dropout_mean_s!r} s.")

    @property
    def measured(self) -> tuple[str, ...]:
        """The measured states, in state order."""
        chosen = set(self.layout) if self.layout is not None else set(STATES)
        return tuple(s for s in STATES if s in chosen)

    def to_attrs(self) -> dict[str, str]:
        """Settings as a JSON attribute."""
        d = asdict(self)
        d["layout"] = list(self.measured)
        return {"sensor_model": json.dumps(d, default=str)}


def apply_sensors(
    record: xr.Dataset,
    model: SensorModel,
    *,
    reference: slice,
    seed: int,
) -> xr.Dataset:
    """Add ``<state>_meas`` variables to a record.

    Parameters
    ----------
    record : xarray.Dataset
        A clean record (all 16 states).
    model : SensorModel
        Sensor settings.
    reference : slice
        Time slice (in seconds, label-based) over which the truth std sets normalized noise:
        the sample's analysis segment.
    seed : int
        Seed of this realisation.

    Returns
    -------
    xarray.Dataset
        A copy of the record with the measurement variables and the sensor attributes.
    """
    rng = np.random.default_rng(seed)
    out = record.copy()
    n = record.sizes["time"]
    dt = float(record.attrs.get("dt", 0.025))
    ref = record.sel(time=reference)
    for state in model.measured:
        truth = record[state].values
        if model.units == "normalized":
            sigma = model.noise * float(ref[state].std())
        else:
            sigma = float((model.physical_sigma or {}).get(state, 0.0))
        y = truth + sigma * rng.standard_normal(n)
        if model.outlier_rate > 0:
            hit = rng.random(n) < model.outlier_rate
            y[hit] += model.outlier_sigma * sigma * rng.choice([-1.0, 1.0], hit.sum())
        if model.dropout_rate > 0:
            mean_len = max(1, int(round(model.dropout_mean_s / dt)))
            n_runs = rng.poisson(model.dropout_rate * n / mean_len)
            for start in rng.integers(0, n, n_runs):
                y[start : start + max(1, int(rng.exponential(mean_len)))] = np.nan
        out[measurement_name(state)] = (
            "time",
            y,
            {
                "units": units(state),
                "long_name": long_name(measurement_name(state)),
                "role": "measurement",
                "noise_std": sigma,
            },
        )
    out.attrs.update(model.to_attrs())
    out.attrs["noise_seed"] = seed
    return out


@dataclass(frozen=True)
class Scaler:
    """Per-channel affine scaling z = (x - mean) / std (method.md §1).

    Fitted on the noisy measurements of the analysis segment and applied to truth,
    measurements and estimates alike.
    """

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, y: np.ndarray, names: Sequence[str] = STATES) -> Scaler:
        """Fit on an (N, n) array (NaN ignored).

        Parameters
        ----------
        y : numpy.ndarray
            Data, shape (N, n), typically the noisy measurements of the analysis segment.
        names : sequence of str
            Channel names, for the error message (default: the 16 states).

        Returns
        -------
        Scaler
            Mean and std per channel.

        Raises
        ------
        DataError
            If a channel has no finite values or is flat: its std is at most
            :data:`~workbench.data.checks.FLAT_RTOL` (1e-9) times its mean's magnitude, so a
            sensor stuck at 0.1 (std about 1e-17, not 0) is refused like one stuck at 0.
        """
        return cls(*check_flat(y, names))

    def transform(self, x: np.ndarray) -> np.ndarray:
        """Scale an (..., n) array."""
        return (np.asarray(x) - self.mean) / self.std

    def inverse(self, z: np.ndarray) -> np.ndarray:
        """Undo :meth:`transform`."""
        return np.asarray(z) * self.std + self.mean

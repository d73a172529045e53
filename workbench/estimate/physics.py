"""The physics baseline columns of an experiment: ``physics_kf`` and ``physics_oracle``.

``physics_kf`` is the causal physics-model KF (:mod:`workbench.baselines.physics`: the built-in
simulator's linearisation, inputs by causal filters of the measured wave elevation and hub
wind, everything designed on the warm-up); ``physics_oracle`` (off by default) is the earlier
baseline, whose inputs are computed by FFT over the whole record — a perfect wave preview, not
an estimator a digital twin could run. On OpenFAST records both apply the simulator's
linearisation to real data (honest model mismatch).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from workbench.baselines import PhysicsBaseline
from workbench.data import BuiltinSource, get_case, get_sample

#: Column name -> causal.
COLUMNS = {"physics_kf": True, "physics_oracle": False}


class PhysicsColumns:
    """The physics baselines of a job, with their caches (hold one across estimates).

    The estimates do not depend on the W-DMD or filter settings, so a sweep or a study that
    repeats a sample reuses them: the memo is keyed by everything they depend on (sample,
    source, sensor model, segment length, settings, variant).

    Parameters
    ----------
    size : int
        Estimates kept (least recently stored dropped first).
    """

    def __init__(self, size: int = 128) -> None:
        self.size = size
        self._base: dict[tuple, PhysicsBaseline] = {}
        self._memo: dict[tuple, np.ndarray] = {}

    def columns(self, sample: str, source, sensors, prep, cfg, full: xr.Dataset) -> dict:
        """The configured physics columns of one sample.

        Parameters
        ----------
        sample : str
            Sample id.
        source : BuiltinSource or OpenFASTSource or None
            Data source (None: built-in).
        sensors : SensorModel
            Sensor model.
        prep : Prepared
            The prepared sample (scaler, segment length).
        cfg : EstimationConfig
            Physics settings (``baseline.physics``, ``baseline.oracle``, ...).
        full : xarray.Dataset
            The whole record (the warm-up lies before the segment).

        Returns
        -------
        dict of numpy.ndarray
            Column name -> (T_seg, 16) scaled estimates.
        """
        wanted = [
            c
            for c, on in (
                ("physics_kf", cfg.baseline.physics),
                ("physics_oracle", cfg.baseline.oracle),
            )
            if on
        ]
        return {c: self._column(c, sample, source, sensors, prep, cfg, full) for c in wanted}

    def _column(self, name, sample, source, sensors, prep, cfg, full) -> np.ndarray:
        src = source if source is not None else BuiltinSource()
        causal = COLUMNS[name]
        settings = cfg.baseline.physics_settings(causal)  # the oracle: the earlier baseline
        n_seg = int(prep.seg.sum())
        key = (sample, repr(src), repr(sensors), n_seg, settings, causal, prep.mean.tobytes())
        if key not in self._memo:
            if len(self._memo) >= self.size:
                self._memo.pop(next(iter(self._memo)))
            self._memo[key] = self._estimate(src, settings, causal, sample, sensors, prep, full)
        return self._memo[key]

    def _estimate(self, src, settings, causal, sample, sensors, prep, full) -> np.ndarray:
        params = getattr(src, "params", None)
        bkey = (repr(params), settings)
        if bkey not in self._base:
            self._base[bkey] = PhysicsBaseline(params, settings)
        case = get_case(get_sample(sample).dlc)
        current = getattr(src, "current", None)
        return self._base[bkey].estimates(
            _segment_of(full, int(prep.seg.sum())),
            mean=prep.mean,
            std=prep.std,
            measured=sensors.measured,
            current=case.current if current is None else current,
            tp=None if case.wave == "still" else case.tp,
            causal=causal,
        )


def _segment_of(full: xr.Dataset, n_seg: int) -> xr.Dataset:
    """The record with its analysis segment cut to the first ``n_seg`` steps."""
    seg = full["in_segment"].values.astype(bool)
    if n_seg >= int(seg.sum()):
        return full
    cut = seg.copy()
    cut[int(np.argmax(seg)) + n_seg :] = False
    return full.assign(in_segment=("time", cut))

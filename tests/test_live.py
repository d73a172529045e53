"""The streaming Estimator: the batch path's numbers, one sample at a time, bounded memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from workbench.data.prepared import prepare
from workbench.data.sensors import Scaler
from workbench.errors import DataError
from workbench.estimate import BaselineSettings, EstimationConfig, estimate
from workbench.filters import PRESETS
from workbench.live import Estimator
from workbench.models.windowed import WindowConfig

IDENTITY = Scaler(np.zeros(16), np.ones(16)), Scaler(np.zeros(2), np.ones(2))


def stream(est: Estimator, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    out = [est.step(y[k], u[k]) for k in range(y.shape[0])]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


@pytest.mark.parametrize(
    "refresh,name", [("every", "astkf"), ("threshold", "sage_husa"), ("every", "adaptive")]
)
def test_streaming_equals_the_batch_path(refresh, name):
    window = WindowConfig(refresh=refresh)
    cfg = EstimationConfig(
        model=window,
        filters=(PRESETS[name],),
        primary=name,
        smoother=False,
        baseline=BaselineSettings(physics=False),
        segment_s=10.0,
        diagnostics=False,
    )
    ds = estimate("S5", cfg)
    p = prepare("S5", history_s=cfg.history_s, segment_s=cfg.segment_s)
    est = Estimator(
        np.sqrt(p.r_diag),
        window,
        PRESETS[name],
        scaler=IDENTITY[0],
        input_scaler=IDENTITY[1],
        calibration_end=int(np.argmax(p.seg)),
    )
    x, std = stream(est, p.ys, p.us)
    ref = ds["estimate"].sel(sample="S5", estimator=name).values
    np.testing.assert_allclose(x[p.seg], ref, rtol=1e-10, atol=1e-10)
    prior = ds["estimate"].sel(sample="S5", estimator=f"{name}_prior").values
    np.testing.assert_allclose(est.info.x_prior, prior[-1], rtol=1e-10, atol=1e-10)
    assert np.isnan(x[: window.window - 1]).all() and np.isfinite(x[window.window - 1 :]).all()
    assert np.all(std[p.seg] > 0) and np.all(std[p.seg] < 1.0)  # below the prior P0 = 1
    if refresh == "threshold":
        assert 0 < int(ds["refresh_count"].sel(sample="S5", estimator=name)) < p.seg.sum()
    if name == "adaptive":  # the noise scales moved, within their bounds
        sq = float(ds["q_scale_mean"].sel(sample="S5", estimator=name))
        sr = float(ds["r_scale_mean"].sel(sample="S5", estimator=name))
        assert 1.0 <= min(sq, sr) and max(sq, sr) <= 50.0 and max(sq, sr) > 1.0


def test_physical_units_and_a_causal_warm_up_scaler():
    p = prepare("S5", history_s=20.0, segment_s=10.0)
    y = p.scaler.inverse(p.ys)  # physical units
    u = p.us * 3.0 + 1.0
    noise = np.sqrt(p.r_diag) * p.scaler.std
    est = Estimator(noise)
    x, std = stream(est, y[:400], u[:400])
    truth = p.scaler.inverse(p.xs[:400])
    err = np.sqrt(np.mean((x[200:] - truth[200:]) ** 2, axis=0))
    raw = np.sqrt(np.mean((y[200:400] - truth[200:]) ** 2, axis=0))
    assert np.all(err < raw)  # better than the sensors, channel by channel
    assert est.ready and est.scaler is not None


def test_missing_components_hold_their_last_value_in_the_window():
    p = prepare("S5", history_s=20.0, segment_s=10.0)
    y = p.ys.copy()
    y[300:340, 3] = np.nan
    est = Estimator(np.sqrt(p.r_diag), scaler=IDENTITY[0], input_scaler=IDENTITY[1])
    x, _ = stream(est, y[:500], p.us[:500])
    assert np.isfinite(x[100:]).all()
    assert est.info.n_obs == 16
    with pytest.raises(DataError, match="noise_std"):
        stream(Estimator(np.ones(3)), y[:100], p.us[:100])


def test_memory_does_not_grow_with_the_record():
    rng = np.random.default_rng(0)
    n_steps = 2500
    y = np.cumsum(rng.standard_normal((n_steps, 16)), axis=0) * 0.05 + rng.standard_normal(
        (n_steps, 16)
    )
    u = rng.standard_normal((n_steps, 2))
    est = Estimator(np.ones(16))

    def peak(steps: range) -> int:
        tracemalloc.start()
        for k in steps:
            est.step(y[k], u[k])
        _, top = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        return top

    for k in range(200):
        est.step(y[k], u[k])
    short = peak(range(200, 500))
    long = peak(range(500, 2500))  # 6.7 times as many steps
    assert long < 1.5 * short + 200_000

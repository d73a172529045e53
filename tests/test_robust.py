"""Noise-robust identification (workbench.models.robust)."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import ConfigError
from workbench.models.robust import fit_robust, kinematic_rows, stabilize
from workbench.models.windowed import WindowConfig


def noisy_system(n=4, m=1, steps=40_000, noise=0.3, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    a = 0.95 * a / np.max(np.abs(np.linalg.eigvals(a)))
    b = rng.standard_normal((n, m))
    u = rng.standard_normal((m, steps - 1))
    x = np.zeros((n, steps))
    for k in range(steps - 1):
        x[:, k + 1] = a @ x[:, k] + b @ u[:, k] + 0.3 * rng.standard_normal(n)
    y = x + noise * rng.standard_normal(x.shape)
    return a, b, y, u, np.full(n, noise**2)


def rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


def test_least_squares_is_biased_and_the_consistent_estimators_are_not():
    a, b, y, u, r = noisy_system()
    a_ls = fit_robust(y, u, method="ls", dt=0.025).A
    a_bc = fit_robust(y, u, method="bcls", dt=0.025, r_diag=r).A
    a_iv = fit_robust(y, u, method="iv", dt=0.025, iv_lags=2).A
    assert rel(a_ls, a) > 0.1  # errors in variables shrink A
    assert rel(a_bc, a) < 0.05 and rel(a_iv, a) < 0.08
    assert rel(a_bc, a) < 0.5 * rel(a_ls, a) and rel(a_iv, a) < 0.5 * rel(a_ls, a)


def test_tls_runs_through_pydmd():
    a, _, y, u, _ = noisy_system(n=4, steps=5000)
    fit = fit_robust(y, u, method="tls", dt=0.025, rank=4, tlsq_rank=4)
    a_t, b_t = fit.A, fit.B
    assert a_t.shape == (4, 4) and b_t.shape == (4, 1) and np.all(np.isfinite(a_t))
    assert fit.method == "tls" and fit.rank == 4 and fit.U_hat is None


def test_kinematic_rows_follow_the_trapezoid_rule():
    rng = np.random.default_rng(1)
    y = rng.standard_normal((4, 2000))
    u = rng.standard_normal((1, 1999))
    scale = np.array([2.0, 3.0, 0.5, 0.1])
    fit = fit_robust(y, u, method="ls", dt=0.025, kinematic=True, scale=scale)
    a, b = fit.A, fit.B
    pos, gain = kinematic_rows(4, 0.025, scale)
    np.testing.assert_allclose(gain, 0.025 * scale[2:] / scale[:2])
    for i, g in zip(pos, gain, strict=True):
        expect = np.zeros(4)
        expect[i] = 1.0
        expect[2 + i] += 0.5 * g
        expect = expect + 0.5 * g * a[2 + i]
        np.testing.assert_allclose(a[i], expect, atol=1e-12)
        np.testing.assert_allclose(b[i], 0.5 * g * b[2 + i], atol=1e-12)


def test_stabilisation_pulls_eigenvalues_inside():
    a = np.diag([1.2, 0.5, -1.1])
    a2, moved = stabilize(a, 0.99)
    assert moved == 2
    np.testing.assert_allclose(np.sort(np.abs(np.linalg.eigvals(a2))), [0.5, 0.99, 0.99])


def test_robust_methods_are_window_configs_and_not_the_fast_path():
    cfg = WindowConfig(method="iv", window=4000, rank=16, kinematic=True)
    assert not cfg.fast and WindowConfig().fast
    with pytest.raises(ConfigError, match="unknown identification method"):
        WindowConfig(method="magic")
    with pytest.raises(ConfigError, match="stabilize must be in"):
        WindowConfig(stabilize=1.5)
    with pytest.raises(ConfigError, match="needs the sensor noise"):
        fit_robust(np.ones((2, 10)), np.ones((1, 9)), method="bcls", dt=0.025)


def test_tlsq_projection_equals_pydmds_compute_tlsq():
    from pydmd.utils import compute_tlsq

    from workbench.models.robust import tlsq_project

    rng = np.random.default_rng(3)
    x = rng.standard_normal((5, 300))
    ours = tlsq_project(x[:, :-1], x[:, 1:], 3)
    ref = compute_tlsq(x[:, :-1], x[:, 1:], 3)
    np.testing.assert_allclose(ours[0], ref[0], atol=1e-12)
    np.testing.assert_allclose(ours[1], ref[1], atol=1e-12)


def test_stabilisation_is_recorded_in_the_experiment():
    from workbench.estimate import BaselineSettings, EstimationConfig, estimate

    wc = WindowConfig(
        method="bcls", window=4000, rank=16, refresh="every_n", every_n=800, stabilize=0.999
    )
    ds = estimate(
        "S1",
        EstimationConfig(
            model=wc, history_s=130, keep_series=False, baseline=BaselineSettings(physics=False)
        ),
    )
    assert "stabilized_eigs" in ds and int(ds["stabilized_eigs"].sum()) >= 0
    assert '"stabilize": 0.999' in ds.attrs["settings"]


@pytest.mark.parametrize("method", ["ls", "iv", "bcls"])
def test_every_method_drops_an_input_by_the_configured_const_tol(method):
    """An input that varies by 1e-7 of its size is kept at the default const_tol (1e-9) and
    dropped (zero B column, flagged) at const_tol=1e-6, on the batched and robust paths alike."""
    from workbench.models.windowed import identify_stack

    a, b, y, u, r = noisy_system(n=4, m=2, steps=3000)
    u[1] = 10.0 + 1e-6 * np.sin(np.arange(u.shape[1]))
    xw, uw = y[None], u[None]
    for tol, dropped in ((1e-9, False), (1e-6, True)):
        cfg = WindowConfig(method=method, window=3000, rank=4, const_tol=tol)
        models = identify_stack(xw, uw, cfg, 0.025, r_diag=r)
        assert bool(models.dropped[0, 1]) is dropped and not models.dropped[0, 0]
        assert bool(np.all(models.B[0, :, 1] == 0)) is dropped

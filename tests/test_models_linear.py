"""One model type: every identification is a LinearModel; one predict; robust W-DMD windows."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import ConfigError, DataError
from workbench.models import (
    DMDcModel,
    LinearModel,
    WindowConfig,
    WindowedDMDc,
    fit_dmd,
    fit_dmdc,
    fit_hankel_dmd,
    fit_robust,
    identify_stack,
    predict,
    residuals,
)
from workbench.models.windowed_source import fit_window

DT = 0.025


def system(n=4, m=2, steps=600, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    a = 0.97 * a / np.max(np.abs(np.linalg.eigvals(a)))
    b = rng.standard_normal((n, m))
    u = rng.standard_normal((m, steps - 1))
    x = np.zeros((n, steps))
    x[:, 0] = rng.standard_normal(n)
    for k in range(steps - 1):
        x[:, k + 1] = a @ x[:, k] + b @ u[:, k] + 0.05 * rng.standard_normal(n)
    return a, b, x + noise * rng.standard_normal(x.shape), u


def oscillations(n=6, steps=400):
    """A noise-free record of three damped oscillations (exactly linear, rank 6)."""
    rng = np.random.default_rng(2)
    t = np.arange(steps) * DT
    x = np.zeros((n, steps))
    for wn, z in [(0.63, 0.02), (1.9, 0.05), (3.3, 0.01)]:
        s = complex(-z * wn, wn * np.sqrt(1 - z**2))
        v = rng.standard_normal(n) + 1j * rng.standard_normal(n)
        x += np.real(v[:, None] * np.exp(s * t)[None, :])
    return x


def _old_dmdc_predict(a, b, x0, u):
    # the free function dmdc.predict this module replaces
    out = np.empty((a.shape[0], u.shape[1] + 1))
    out[:, 0] = x0
    bu = b @ u
    for k in range(u.shape[1]):
        out[:, k + 1] = a @ out[:, k] + bu[:, k]
    return out


def _old_modal_predict(res, steps):
    # the former DMDResult.predict: the modal reconstruction from the amplitudes
    k = np.arange(steps)
    return np.real(res.modes @ (res.amplitudes[:, None] * res.eigs[:, None] ** k[None]))


def _identifications():
    _, _, x, u = system(noise=0.05)
    r = np.full(4, 0.05**2)
    robust = WindowConfig(method="bcls", window=300, rank=4, stabilize=0.99)
    w = WindowedDMDc(x, u, WindowConfig(window=100, rank=3), DT)
    return {
        "fit_dmd": lambda: fit_dmd(x, DT, rank=4),
        "fit_hankel_dmd": lambda: fit_hankel_dmd(x, DT, d=2, rank=6),
        "fit_dmdc_ls": lambda: fit_dmdc(x, u, rank=3, dt=DT),
        "fit_dmdc_proctor": lambda: fit_dmdc(x, u, rank=3, dt=DT, method="proctor"),
        "fit_robust_ls": lambda: fit_robust(x, u, method="ls", dt=DT),
        "fit_robust_bcls": lambda: fit_robust(x, u, method="bcls", dt=DT, r_diag=r),
        "fit_robust_iv": lambda: fit_robust(x, u, method="iv", dt=DT),
        "fit_robust_tls": lambda: fit_robust(x, u, method="tls", dt=DT, rank=3),
        "fit_robust_kinematic": lambda: fit_robust(
            x, u, method="iv", dt=DT, kinematic=True, scale=np.ones(4)
        ),
        "windowed_fast": lambda: w.identify([150, 151]).model(1),
        "windowed_robust": lambda: WindowedDMDc(x, u, robust, DT, r_diag=r).identify(350).model(0),
        "identify_stack": lambda: identify_stack(
            x[None, :, :100], u[None, :, :99], w.cfg, DT
        ).model(0),
        "fit_window_robust": lambda: fit_window(x[:, :300], u[:, :299], robust, DT, r_diag=r),
    }


@pytest.mark.parametrize("name", list(_identifications()))
def test_every_identification_returns_a_linear_model(name):
    model = _identifications()[name]()
    m = 0 if name.startswith(("fit_dmd", "fit_hankel")) and "dmdc" not in name else 2
    assert isinstance(model, LinearModel), name
    n = model.A.shape[0]
    assert model.A.shape == (n, n) and model.B.shape == (n, m), name
    assert (model.n, model.m, model.dt) == (n, m, DT)
    assert np.isrealobj(model.A) and np.all(np.isfinite(model.A))
    assert isinstance(model, DMDcModel) == (m > 0)


def test_predict_is_the_former_dmdc_forecast_bit_for_bit():
    _, _, x, u = system(seed=3)
    for model in (
        fit_dmdc(x, u, rank=3, dt=DT),
        fit_robust(x, u, method="iv", dt=DT),
        WindowedDMDc(x, u, WindowConfig(rank=3), DT).identify(300).model(0),
    ):
        u_new = np.random.default_rng(4).standard_normal((2, 80))
        ref = _old_dmdc_predict(model.A, model.B, x[:, 5], u_new)
        np.testing.assert_array_equal(predict(model, x[:, 5], u_new), ref)
        np.testing.assert_array_equal(predict(model, x[:, 5], u_new, steps=80), ref)
        np.testing.assert_array_equal(
            residuals(model, x, u), x[:, 1:] - (model.A @ x[:, :-1] + model.B @ u)
        )


def test_dmd_operator_forecasts_what_the_modal_reconstruction_gives():
    x = oscillations()
    for res in (fit_dmd(x, DT, rank=6), fit_hankel_dmd(x, DT, d=2, rank=6)):
        old = _old_modal_predict(res, 120)
        np.testing.assert_array_equal(res.reconstruct(120), old)
        ours = predict(res, old[:, 0], steps=119)
        np.testing.assert_allclose(ours, old, atol=1e-9 * np.abs(old).max())
    res = fit_dmd(x, DT, rank=6)
    # exactly linear data: the operator propagates the record itself, from any of its states
    np.testing.assert_allclose(
        predict(res, x[:, 100], steps=200), x[:, 100:301], atol=1e-8 * np.abs(x).max()
    )
    assert np.abs(residuals(res, x)).max() < 1e-8 * np.abs(x).max()


def test_predict_and_residuals_refuse_wrong_shapes_in_one_sentence():
    _, _, x, u = system()
    m = fit_dmdc(x, u, rank=3, dt=DT)
    auto = fit_dmd(x, DT, rank=3)
    cases = [
        (lambda: predict(m, np.ones(3), u), DataError, "x0 has 3 entries"),
        (lambda: predict(m, x[:, 0], u[:1]), DataError, r"shape \(1, 599\); the model has 2"),
        (lambda: predict(m, x[:, 0]), DataError, "the model has 2 inputs"),
        (lambda: predict(m, x[:, 0], u, steps=3), DataError, "599 input columns for 3 steps"),
        (lambda: predict(auto, x[:, 0]), ConfigError, "needs the number of steps"),
        (lambda: predict(auto, x[:, 0], steps=-1), ConfigError, "non-negative integer"),
        (lambda: predict(auto, x[:, 0], steps=2.5), ConfigError, "non-negative integer"),
        (lambda: residuals(m, x), DataError, "the model has 2 inputs"),
        (lambda: residuals(m, x[:3], u), DataError, "snapshots have 3 states"),
    ]
    for call, err, msg in cases:
        with pytest.raises(err, match=msg):
            call()
    assert predict(auto, x[:, 0], np.zeros((0, 7))).shape == (4, 8)


@pytest.mark.parametrize(
    "settings",
    [
        dict(method="bcls", stabilize=0.95),
        dict(method="iv", iv_lags=3, kinematic=True),
        dict(method="tls", rank=3, tlsq_rank=3),
    ],
    ids=["bcls_stabilized", "iv_kinematic", "tls"],
)
def test_windowed_robust_identification_equals_fit_robust_on_each_window(settings):
    _, _, x, u = system(noise=0.1, steps=900, seed=7)
    r, scale = np.full(4, 0.01), np.array([1.0, 2.0, 0.5, 0.3])
    cfg = WindowConfig(**{"window": 400, "rank": 4, **settings})
    ends = np.array([399, 520, 899])
    res = WindowedDMDc(x, u, cfg, DT, r_diag=r, scale=scale).identify(ends)
    stack = identify_stack(
        np.stack([x[:, e - 399 : e + 1] for e in ends]),
        np.stack([u[:, e - 399 : e] for e in ends]),
        cfg,
        DT,
        r_diag=r,
        scale=scale,
    )
    assert res.A_tilde is None and res.U_hat is None and np.isnan(res.sigma_gap).all()
    for i, e in enumerate(ends):
        ref = fit_robust(
            x[:, e - 399 : e + 1],
            u[:, e - 399 : e],
            method=cfg.method,
            dt=DT,
            r_diag=r,
            rank=cfg.rank if cfg.rank < 4 else None,
            iv_lags=cfg.iv_lags,
            tlsq_rank=cfg.tlsq_rank,
            kinematic=cfg.kinematic,
            scale=scale,
            stabilize_rho=cfg.stabilize,
        )
        for got in (res.model(i), stack.model(i)):
            np.testing.assert_array_equal(got.A, ref.A)
            np.testing.assert_array_equal(got.B, ref.B)
            np.testing.assert_array_equal(got.dropped, ref.dropped)
            assert (got.method, got.rank, got.moved_eigs) == (ref.method, ref.rank, ref.moved_eigs)
            assert got.U_hat is None and got.p is None
    if cfg.stabilize:
        assert res.moved_eigs.sum() == sum(res.model(i).moved_eigs for i in range(3))
        assert np.abs(np.linalg.eigvals(res.A)).max() <= 0.95 + 1e-9


def test_windowed_robust_identification_needs_its_extras():
    _, _, x, u = system(steps=500)
    cfg = WindowConfig(method="bcls", window=400, rank=4)
    with pytest.raises(ConfigError, match="needs the sensor noise variances"):
        WindowedDMDc(x, u, cfg, DT).identify(450)
    with pytest.raises(DataError, match=r"r_diag has shape \(3,\)"):
        WindowedDMDc(x, u, cfg, DT, r_diag=np.ones(3))
    kin = WindowConfig(method="iv", window=400, rank=4, kinematic=True)
    with pytest.raises(ConfigError, match="needs the channel scales"):
        WindowedDMDc(x, u, kin, DT).identify(450)


def test_the_streaming_estimator_refreshes_noise_robust_models():
    # bcls needs the sensor noise and the kinematic rows the channel scales at every refresh
    from workbench.data import load_sample, state_matrix
    from workbench.data.schema import input_matrix
    from workbench.live import Estimator

    ds = load_sample("S5", history_s=20)
    x, y, u = state_matrix(ds, "truth"), state_matrix(ds, "measurement"), input_matrix(ds)
    wc = WindowConfig(
        method="bcls", window=400, rank=16, refresh="every_n", every_n=100, kinematic=True
    )
    est = Estimator(noise_std=0.5 * np.nanstd(x, axis=0), window=wc)
    x_hat = np.array([est.step(a, b)[0] for a, b in zip(y[:700], u[:700], strict=True)])
    assert np.isnan(x_hat[:399]).all() and np.isfinite(x_hat[400:]).all()
    assert est.source.moved.sum() == 0  # no stabilisation configured

"""The simulator's linearisation and the physics-KF baseline."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.data import load_record
from workbench.data.simulate import SimulatorParams
from workbench.data.simulate.linear import linearize, physics_inputs
from workbench.data.sources import _model
from workbench.estimate import EstimationConfig, estimate
from workbench.filters.steady import run_steady_state, steady_state_gain


@pytest.fixture(scope="module")
def model():
    return _model(SimulatorParams())


def test_linearisation_is_stable_and_reproduces_the_nonlinear_response(model):
    rec = load_record("DLC1")  # regular waves, steady wind: small-amplitude linear regime
    force, rotor = physics_inputs(model, rec["Wave1Elev"].values, rec["Wind1VelX"].values)
    vel = [
        "PtfmSurge_dot",
        "PtfmSway_dot",
        "PtfmHeave_dot",
        "PtfmRoll_dot",
        "PtfmPitch_dot",
        "PtfmYaw_dot",
    ]
    sv = np.array([rec[v].sel(time=slice(200, None)).std().item() for v in vel])
    sv[3:] *= np.pi / 180
    lm = linearize(model, 10.0, velocity_std=sv)
    assert np.abs(np.linalg.eigvals(lm.A)).max() < 1.0
    t = rec.sizes["time"]
    w = np.zeros((t, 14))
    w[:, :6] = force
    w[:-1, 6:12] = force[1:]
    w[:, 12:] = rotor[:, None] - 10.0
    y = run_steady_state(
        lm.A, lm.B, lm.C, lm.D, lm.y_op, np.zeros((lm.order, 16)), np.full((t, 16), np.nan), w, 0, t
    )  # open loop
    sel = slice(40 * 400, None)
    for j, name in (
        (0, "PtfmSurge"),
        (2, "PtfmHeave"),
        (4, "PtfmPitch"),
        (6, "TTDspFA"),
        (7, "RotSpeed"),
    ):
        truth = rec[name].values[sel]
        assert np.corrcoef(truth, y[sel, j])[0, 1] > 0.99, name
        assert abs(y[sel, j].std() / truth.std() - 1) < 0.05, name


def test_steady_state_gain_solves_the_riccati_equation():
    rng = np.random.default_rng(0)
    a = 0.9 * np.eye(3) + 0.05 * rng.standard_normal((3, 3))
    c = rng.standard_normal((2, 3))
    q, r = 0.1 * np.eye(3), 0.2 * np.eye(2)
    k = steady_state_gain(a, c, q, r)
    # iterate the Riccati recursion to convergence and compare
    p = np.eye(3)
    for _ in range(2000):
        pm = a @ p @ a.T + q
        kk = pm @ c.T @ np.linalg.inv(c @ pm @ c.T + r)
        p = (np.eye(3) - kk @ c) @ pm
    np.testing.assert_allclose(k, kk, rtol=1e-8)


def test_physics_kf_is_an_estimator_of_every_comparison():
    ds = estimate("S13", EstimationConfig(keep_series=False))
    assert "physics_kf" in ds["estimator"].values
    assert float(ds["ratio_to_measure"].sel(sample="S13", estimator="physics_kf")) < 0.3
    off = estimate("S13", EstimationConfig(keep_series=False, physics=False))
    assert "physics_kf" not in off["estimator"].values


def test_steady_state_filter_matches_the_textbook_recursion_with_missing_steps():
    rng = np.random.default_rng(3)
    n, q, m, t = 5, 2, 3, 300
    a = 0.9 * np.eye(n) + 0.05 * rng.standard_normal((n, n))
    b, c, d = rng.standard_normal((n, m)), rng.standard_normal((q, n)), rng.standard_normal((q, m))
    off = rng.standard_normal(q)
    k = steady_state_gain(a, c, 0.1 * np.eye(n), 0.3 * np.eye(q))
    w, y = rng.standard_normal((t, m)), rng.standard_normal((t, q))
    y[[40, 41, 200], 1] = np.nan  # dropouts: pure prediction steps
    c_out, d_out, off_out = rng.standard_normal((4, n)), rng.standard_normal((4, m)), np.ones(4)
    got = run_steady_state(a, b, c, d, off, k, y, w, 10, 250, outputs=(c_out, d_out, off_out))
    xi, ref = np.zeros(n), np.full((t, 4), np.nan)
    for j in range(11, 250):
        xp = a @ xi + b @ w[j - 1]
        xi = xp + k @ (y[j] - c @ xp - d @ w[j] - off) if np.isfinite(y[j]).all() else xp
        ref[j] = c_out @ xi + d_out @ w[j] + off_out
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-12)

"""DMDc estimators, prediction, residuals, constant inputs and argument checks."""

from __future__ import annotations

import numpy as np
import pytest
from pydmd import DMDc

from workbench.errors import ConfigError, DataError
from workbench.models import fit_dmdc, predict, residuals

DT = 0.025


def random_system(n=6, m=2, steps=400, seed=0, const_input=None):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    a = 0.95 * a / np.max(np.abs(np.linalg.eigvals(a)))
    b = rng.standard_normal((n, m))
    u = rng.standard_normal((m, steps - 1))
    if const_input is not None:
        u[const_input] = 0.0
    x = np.zeros((n, steps))
    x[:, 0] = rng.standard_normal(n)
    for k in range(steps - 1):
        x[:, k + 1] = a @ x[:, k] + b @ u[:, k]
    return a, b, x, u


@pytest.mark.parametrize("method", ["ls", "proctor"])
def test_recovers_a_known_stable_system_exactly(method):
    a, b, x, u = random_system()
    m = fit_dmdc(x, u, rank=6, dt=DT, method=method)
    assert np.abs(m.A - a).max() < 1e-10 and np.abs(m.B - b).max() < 1e-10
    assert np.abs(residuals(m, x, u)).max() < 1e-10


def test_full_rank_dmdc_equals_least_squares():
    _, _, x, u = random_system(seed=3)
    x = x + 0.01 * np.random.default_rng(1).standard_normal(x.shape)  # not an exact model
    ls = fit_dmdc(x, u, rank=6, dt=DT, method="ls")
    pr = fit_dmdc(x, u, rank=6, dt=DT, method="proctor")
    theta = np.linalg.lstsq(np.vstack([x[:, :-1], u]).T, x[:, 1:].T, rcond=None)[0].T
    np.testing.assert_allclose(ls.A, theta[:, :6], atol=1e-10)
    np.testing.assert_allclose(pr.A, ls.A, atol=1e-10)
    np.testing.assert_allclose(pr.B, ls.B, atol=1e-10)


@pytest.mark.parametrize("rank", [2, 3, 4, 5])
def test_proctor_form_matches_pydmd(rank):
    _, _, x, u = random_system(seed=7)
    x = x + 0.05 * np.random.default_rng(2).standard_normal(x.shape)
    ours = fit_dmdc(x, u, rank=rank, dt=DT, method="proctor")
    ref = DMDc(svd_rank=rank, svd_rank_omega=-1)
    ref.fit(x, u)
    a_ref = ref.basis @ ref.operator.as_numpy_array @ ref.basis.T.conj()
    assert np.linalg.norm(ours.A - a_ref) / np.linalg.norm(a_ref) < 1e-10
    assert np.linalg.norm(ours.B - ref.B) / np.linalg.norm(ref.B) < 1e-10
    # the reduced operators live in the basis U^: A = U^ A~ U^T, B = U^ B~
    np.testing.assert_allclose(ours.U_hat @ ours.A_tilde @ ours.U_hat.T, ours.A, atol=1e-12)


def test_projected_least_squares_definition():
    _, _, x, u = random_system(seed=9)
    x = x + 0.05 * np.random.default_rng(3).standard_normal(x.shape)
    m = fit_dmdc(x, u, rank=3, dt=DT, method="ls")
    theta = np.linalg.lstsq(np.vstack([x[:, :-1], u]).T, x[:, 1:].T, rcond=None)[0].T
    uh = np.linalg.svd(x[:, 1:], full_matrices=False)[0][:, :3]
    p = uh @ uh.T
    np.testing.assert_allclose(m.A, p @ theta[:, :6] @ p, atol=1e-12)
    np.testing.assert_allclose(m.B, p @ theta[:, 6:], atol=1e-12)


def test_multistep_prediction_from_any_state_with_any_inputs():
    a, b, x, u = random_system()
    m = fit_dmdc(x, u, rank=6, dt=DT)
    rng = np.random.default_rng(4)
    x0 = rng.standard_normal(6)
    u_new = rng.standard_normal((2, 50))
    xs = predict(m, x0, u_new)
    ref = np.empty_like(xs)
    ref[:, 0] = x0
    for k in range(50):
        ref[:, k + 1] = a @ ref[:, k] + b @ u_new[:, k]
    np.testing.assert_allclose(xs, ref, atol=1e-9)
    with pytest.raises(DataError, match="x0 has 3 entries"):
        predict(m, np.ones(3), u_new)


def test_ridge_is_least_squares_at_zero_and_shrinks_otherwise():
    _, _, x, u = random_system(seed=11)
    x = x + 0.05 * np.random.default_rng(5).standard_normal(x.shape)
    base = fit_dmdc(x, u, rank=6, dt=DT)
    np.testing.assert_allclose(fit_dmdc(x, u, rank=6, dt=DT, ridge=0.0).A, base.A)
    big = fit_dmdc(x, u, rank=6, dt=DT, ridge=1e3)
    assert np.linalg.norm(big.A) < np.linalg.norm(base.A)


@pytest.mark.parametrize("method", ["ls", "proctor"])
def test_constant_input_is_dropped_with_a_zero_b_column(method):
    a, b, x, u = random_system(const_input=1)  # e.g. steady wind: u_2 constant
    m = fit_dmdc(x, u + np.array([[0.0], [10.0]]), rank=6, dt=DT, method=method)
    assert list(m.dropped) == [False, True]
    assert np.all(m.B[:, 1] == 0) and np.all(m.B_tilde[:, 1] == 0)
    assert np.abs(m.A - a).max() < 1e-9 and np.abs(m.B[:, 0] - b[:, 0]).max() < 1e-9
    assert np.isfinite(m.cond_omega)


@pytest.mark.parametrize(
    "kwargs,exc,msg",
    [
        (dict(rank=7), ConfigError, "larger than the state dimension 6"),
        (dict(rank=0), ConfigError, "at least 1"),
        (dict(rank=3, method="svd"), ConfigError, "unknown DMDc method"),
        (dict(rank=3, ridge=-1.0), ConfigError, "ridge must be a non-negative"),
        (dict(rank=3, method="proctor", p=2), ConfigError, "p = 2 must be between"),
    ],
)
def test_bad_arguments(kwargs, exc, msg):
    _, _, x, u = random_system()
    with pytest.raises(exc, match=msg):
        fit_dmdc(x, u, dt=DT, **kwargs)


def test_bad_data():
    _, _, x, u = random_system()
    bad = x.copy()
    bad[0, 5] = np.inf
    with pytest.raises(DataError, match="non-finite"):
        fit_dmdc(bad, u, rank=3, dt=DT)
    with pytest.raises(DataError, match="inputs have 10 columns"):
        fit_dmdc(x, u[:, :10], rank=3, dt=DT)
    with pytest.raises(DataError, match="cannot identify"):
        fit_dmdc(x[:, :6], u[:, :5], rank=3, dt=DT)

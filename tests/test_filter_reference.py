"""The batched engine equals the single-run reference filter, step by step; the ASTKF pieces.

``run_filters`` runs a batch mixing every preset and switch; ``AdaptiveKalmanFilter`` runs
each of those runs alone. Priors, posteriors, their covariances, lambda, NIS, the final Q, R,
P and the safeguard counters agree to 1e-10 relative. Then hand-computed checks of
``fading_factor``, ``sage_husa_weight``, ``project_psd`` and ``ForecastMonitor``, and of the
PSD-by-construction R estimator.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from workbench.errors import ConfigError
from workbench.filters import PRESETS, AdaptiveKalmanFilter, run_filters
from workbench.filters.astkf import fading_factor, project_psd, sage_husa_weight
from workbench.filters.kalman import floor_eigenvalues
from workbench.filters.settings import preset
from workbench.models.source import ForecastMonitor, ModelStep

RTOL = 1e-10
STEPS = 300
START = 1

#: every preset and every switch, one run each
VARIANTS = [
    PRESETS["kf"],
    PRESETS["stf"],
    PRESETS["sage_husa"],
    PRESETS["astkf"],
    preset("astkf", q_form="consistent"),
    preset("astkf", weight="classical"),
    preset("astkf", adapt_r=True),
    preset("astkf", psd_estimators=True),
    preset("astkf", psd_estimators=True, adapt_r=True),
    preset("stf", beta=1.5),
    preset("stf", lambda_max=1.2),
    preset("sage_husa", adapt_r=True, weight="classical", q_form="consistent"),
    preset("sage_husa", adapt_r=True, psd_estimators=True, weight="classical"),
    preset("astkf", adapt_r=True, eps=1e-2),  # its own eigenvalue floor in a batch of 1e-6
    PRESETS["adaptive"],
    preset("adaptive", scale_r=False),
    preset("adaptive", scale_prior=float("inf"), scale_min=0.05, scale_alpha=0.05),
]
CAPPED = VARIANTS.index(preset("stf", lambda_max=1.2))


def label(settings):
    """The preset's name and the switches that differ from it, e.g. ``astkf(adapt_r=True)``."""
    base = PRESETS[settings.name].to_dict()
    diff = [f"{k}={v!r}" for k, v in settings.to_dict().items() if base[k] != v]
    return f"{settings.name}({', '.join(diff)})"


def stable(n, m, seed, radius=0.95):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    return radius * a / np.max(np.abs(np.linalg.eigvals(a))), rng.standard_normal((n, m))


def orthogonal(n, rng):
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


def simulate(a, b, h, steps, seed, switch=None):
    """Truth from (a, b), abruptly changed to ``switch`` at mid-run; y = h x + noise."""
    rng = np.random.default_rng(seed)
    n, m = b.shape
    x = np.zeros((steps, n))
    u = rng.standard_normal((steps, m))
    for k in range(1, steps):
        ak = a if switch is None or k < steps // 2 else switch
        x[k] = ak @ x[k - 1] + b @ u[k - 1] + 0.1 * rng.standard_normal(n)
    y = x @ h.T + np.sqrt(0.2) * rng.standard_normal((steps, h.shape[0]))
    return y, u


def knock_out(y, seed):
    """NaN at about 3 % of the components and one total dropout step."""
    rng = np.random.default_rng(seed)
    y = y.copy()
    y[rng.random(y.shape) < 0.03] = np.nan
    y[rng.integers(10, y.shape[0])] = np.nan
    return y


# --------------------------------------------------------------------------- cases
# A case: per-run measurements and inputs, initial values, the engine's H argument and one
# model function per run, k -> (A, B) or (A, B, H_k, T_k), that the engine (stacked over the
# runs) and the reference (run by run) both use.


def _case(systems, h, h_filter, models, seed):
    """Data of each run from its system with a model mismatch and a mid-run switch."""
    ys, us = [], []
    for i, (a, b) in enumerate(systems):
        a_true, _ = stable(a.shape[0], b.shape[1], seed + 100 + i)
        y, u = simulate(0.9 * a + 0.1 * a_true, b, h, STEPS, seed + i, switch=a_true)
        ys.append(knock_out(y, seed + 200 + i) if i % 2 else y)
        us.append(u)
    runs, (q, n) = len(systems), h_filter.shape
    return {
        "y": np.stack(ys),
        "u": np.stack(us),
        "h": h_filter,
        "models": models,
        "x0": np.zeros((runs, n)),
        "p0": np.repeat(np.eye(n)[None], runs, 0),
        "q0": np.repeat(0.01 * np.eye(n)[None], runs, 0),
        "r0": np.repeat(0.2 * np.eye(q)[None], runs, 0),
    }


def fixed_case(n, rows, seed):
    """One fixed random system per run; H = those rows of I (all rows: H = I)."""
    systems = [stable(n, 2, seed + i) for i in range(len(VARIANTS))]
    h = np.eye(n)[rows]
    return _case(systems, h, h, [lambda k, s=s: s for s in systems], seed)


def time_varying_case(n, rows, seed):
    """A new model at every step: A_k = A + 0.05 sin(k/7 + i) E, B_k = (1 + 0.1 cos k) B."""
    rng = np.random.default_rng(seed)
    systems = [stable(n, 2, seed + i, radius=0.9) for i in range(len(VARIANTS))]
    models = []
    for i, (a, b) in enumerate(systems):
        e = rng.standard_normal((n, n)) / n
        models.append(
            lambda k, a=a, b=b, e=e, i=i: (
                a + 0.05 * np.sin(k / 7 + i) * e,
                (1 + 0.1 * np.cos(k)) * b,
            )
        )
    h = np.eye(n)[rows]
    return _case(systems, h, h, models, seed)


def reduced_case(n, r, rows, seed):
    """Reduced coordinates z = U_k^T x in a basis U_k (n x r) that turns at every step.

    The model in force at step k is (U_k^T A U_k, U_k^T B, H U_k, T_k = U_k^T U_(k-1)).
    """
    rng = np.random.default_rng(seed)
    systems = [stable(n, 2, seed + i) for i in range(len(VARIANTS))]
    h = np.eye(n)[rows]
    models, first = [], []
    for a, b in systems:
        gen = rng.standard_normal((n, n))
        turn = np.eye(n) + 0.02 * (gen - gen.T)  # about a small rotation per step
        bases = [orthogonal(n, rng)[:, :r]]
        for _ in range(STEPS):
            bases.append(np.linalg.qr(turn @ bases[-1])[0])
        models.append(
            lambda k, a=a, b=b, bs=bases: (
                bs[k].T @ a @ bs[k],
                bs[k].T @ b,
                h @ bs[k],
                bs[k].T @ bs[k - 1],
            )
        )
        first.append(h @ bases[0])
    return _case(systems, h, first[0], models, seed)


CASES = {
    "H=I": lambda: fixed_case(8, slice(None), seed=10),
    "partial H": lambda: fixed_case(12, [0, 1, 3, 4, 7, 9], seed=20),
    "time-varying": lambda: time_varying_case(6, [0, 2, 3, 5], seed=30),
    "reduced with T": lambda: reduced_case(16, 6, list(range(0, 16, 2)), seed=40),
}


class engine_models:  # noqa: N801 - used like a function
    """A model source from each run's model function, stacked over the batch."""

    def __init__(self, models: list[Callable]) -> None:
        self.models = models

    def model(self, k, refresh, posterior):  # noqa: ARG002
        got = [m(k) for m in self.models]
        parts = [np.stack([g[j] for g in got]) for j in range(len(got[0]))]
        return ModelStep(parts[0], parts[1], np.ones(len(got), bool), *parts[2:])


def reference_run(case, i):
    """Run i alone through the reference; the per-step records."""
    models = case["models"][i]
    f = AdaptiveKalmanFilter(
        *models(START)[:2],
        case["h"],
        VARIANTS[i],
        x0=case["x0"][i],
        P0=case["p0"][i],
        Q0=case["q0"][i],
        R0=case["r0"][i],
    )
    names = ("x_prior", "x", "P_prior", "P", "lam", "nis")
    rec = {name: [] for name in names}
    for k in range(START, STEPS):
        f.set_model(*models(k))
        f.predict(case["u"][i, k - 1])
        f.update(case["y"][i, k])
        for name in names:
            rec[name].append(np.copy(getattr(f, name)))
    return f, {name: np.array(v) for name, v in rec.items()}


def assert_close(actual, expected, what):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert np.array_equal(np.isnan(actual), np.isnan(expected)), f"{what}: NaN at other steps"
    actual, expected = np.nan_to_num(actual), np.nan_to_num(expected)
    scale = np.abs(expected).max()
    err = np.abs(actual - expected).max() / (scale if scale > 0 else 1.0)
    assert err <= RTOL, f"{what}: relative difference {err:.1e}"


@pytest.mark.parametrize("name", list(CASES))
def test_engine_equals_the_reference_step_by_step(name):
    case = CASES[name]()
    runs = len(VARIANTS)
    assert np.isnan(case["y"]).any() and np.isnan(case["y"]).all(axis=2).any()
    res = run_filters(
        case["y"],
        case["u"],
        case["h"],
        VARIANTS,
        engine_models(case["models"]),
        x0=case["x0"],
        p0=case["p0"],
        q0=case["q0"],
        r0=case["r0"],
        start=START,
        dt=0.025,
        store_cov=np.ones(runs, bool),
    )
    s = slice(START, None)
    for i in range(runs):
        f, ref = reference_run(case, i)
        what = f"{name}, run {i} {label(VARIANTS[i])}"
        assert_close(res.x_prior[i, s], ref["x_prior"], f"x_prior, {what}")
        assert_close(res.x_post[i, s], ref["x"], f"x_post, {what}")
        assert_close(res.P_prior[i, s], ref["P_prior"], f"P_prior, {what}")
        assert_close(res.P_post[i, s], ref["P"], f"P_post, {what}")
        assert_close(res.lam[i, s], ref["lam"], f"lambda, {what}")
        assert_close(res.nis[i, s], ref["nis"], f"NIS, {what}")
        assert_close(res.P_final[i], f.P, f"final P, {what}")
        assert_close(res.Q_final[i], f.Q, f"final Q, {what}")
        assert_close(res.R_final[i], f.R, f"final R, {what}")
        assert {c: int(v[i]) for c, v in res.counters.items()} == f.counters, what
    # the switches did something: fading above 1, the cap reached, projections counted
    assert res.lam[[VARIANTS.index(PRESETS["stf"])], s].max() > 1.5
    assert res.counters["lambda_capped"][CAPPED] > 0
    assert res.counters["psd_q"].sum() > 0
    # R from the innovation (step 6) needs the floor; R from the post-fit residual does not
    assert res.counters["psd_r"][VARIANTS.index(preset("astkf", adapt_r=True))] > 0
    psd_r_runs = [i for i, v in enumerate(VARIANTS) if v.adapt_r and v.psd_estimators]
    assert res.counters["psd_r"][psd_r_runs].tolist() == [0] * len(psd_r_runs)


# --------------------------------------------------------------------------- the reference


def test_reference_kf_equals_filterpy_and_p_prior_gets_lambda_in_update():
    from filterpy.kalman import KalmanFilter

    a, b = stable(5, 2, seed=1)
    h = np.eye(5)[[0, 2, 4]]
    y, u = simulate(a, b, h, 200, seed=2)
    ref = AdaptiveKalmanFilter(a, b, h, PRESETS["kf"], Q0=0.01 * np.eye(5), R0=0.2 * np.eye(3))
    fp = KalmanFilter(dim_x=5, dim_z=3, dim_u=2)
    fp.F, fp.B, fp.H, fp.Q, fp.R = a, b, h, 0.01 * np.eye(5), 0.2 * np.eye(3)
    fp.x, fp.P = np.zeros(5), np.eye(5)
    for k in range(1, 200):
        ref.predict(u[k - 1])
        fp.predict(u=u[k - 1])
        np.testing.assert_allclose(ref.x_prior, fp.x, rtol=1e-12, atol=1e-12)
        ref.update(y[k])
        fp.update(y[k])
        np.testing.assert_allclose(ref.x, fp.x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ref.P, fp.P, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ref.K, fp.K, rtol=1e-12, atol=1e-12)
    # strong tracking: predict() leaves lambda out of P^-, update() puts it in
    stf = AdaptiveKalmanFilter(a, b, h, PRESETS["stf"], x0=np.full(5, 10.0))
    stf.predict(u[0])
    apa_q = a @ a.T + 0.01 * np.eye(5)
    np.testing.assert_allclose(stf.P_prior, apa_q, rtol=1e-14)
    stf.update(y[1])
    assert stf.lam > 1.5
    np.testing.assert_allclose(stf.P_prior, stf.lam * a @ a.T + 0.01 * np.eye(5), rtol=1e-14)


def test_reference_skips_missing_rows_and_refuses_bad_shapes():
    a, b = stable(4, 1, seed=3)
    f = AdaptiveKalmanFilter(a, b, np.eye(4), PRESETS["kf"])
    f.predict(np.ones(1))
    p_prior = f.P_prior.copy()
    f.update(np.array([1.0, np.nan, 2.0, np.nan]))
    assert f.obs.tolist() == [True, False, True, False]
    assert f.K.shape == (4, 2) and f.S.shape == (2, 2)
    h = np.eye(4)[[0, 2]]
    k = p_prior @ h.T @ np.linalg.inv(h @ p_prior @ h.T + 0.2 * np.eye(2))
    np.testing.assert_allclose(f.K, k, rtol=1e-12)
    f.predict(np.ones(1))
    x_prior, p_prior = f.x_prior.copy(), f.P_prior.copy()
    f.update(np.full(4, np.nan))  # a total dropout: the posterior is the prior
    np.testing.assert_array_equal(f.x, x_prior)
    np.testing.assert_allclose(f.P, p_prior, rtol=1e-15)
    assert np.isnan(f.nis)  # no observed row: no NIS
    with pytest.raises(ConfigError, match=r"R0 has shape \(3, 3\); expected \(4, 4\)"):
        AdaptiveKalmanFilter(a, b, np.eye(4), R0=np.eye(3))
    with pytest.raises(ConfigError, match="do not fit"):
        AdaptiveKalmanFilter(a, b, np.eye(3))


# --------------------------------------------------------------------------- PSD estimator of R


def test_psd_r_estimator_uses_r_prev_for_the_gain_and_the_post_fit_residual():
    a, b = stable(3, 1, seed=4)
    s = preset("astkf", adapt_r=True, psd_estimators=True, alpha=0.1)
    r0 = np.diag([0.1, 0.2, 0.3])
    f = AdaptiveKalmanFilter(a, b, np.eye(3), s, x0=np.ones(3), R0=r0)
    f.predict(np.zeros(1))
    y = np.array([0.3, -0.2, 0.5])
    f.update(y)
    np.testing.assert_allclose(f.K, f.P_prior @ np.linalg.inv(f.P_prior + r0), rtol=1e-12)
    e = y - f.x
    np.testing.assert_allclose(f.R, 0.9 * r0 + 0.1 * (np.outer(e, e) + f.P), rtol=1e-12)


def test_psd_r_estimator_finds_the_true_r_without_projections():
    a, b = stable(3, 1, seed=4)
    q = 0.02 * np.eye(3)
    r_true = np.diag([0.1, 0.3, 0.6])
    rng = np.random.default_rng(9)
    steps = 30_000
    x = np.zeros((steps, 3))
    u = rng.standard_normal((steps, 1))
    for k in range(1, steps):
        x[k] = a @ x[k - 1] + b @ u[k - 1] + np.sqrt(0.02) * rng.standard_normal(3)
    y = x + rng.standard_normal(x.shape) * np.sqrt(np.diag(r_true))
    res = run_filters(
        y[None],
        u[None],
        np.eye(3),
        [preset("kf", adapt_r=True, psd_estimators=True, alpha=0.002)],
        engine_models([lambda k: (a, b)]),
        x0=np.zeros((1, 3)),
        p0=np.eye(3)[None],
        q0=q[None],
        r0=2 * r_true[None],
        start=1,
        dt=0.025,
    )
    est = np.diag(res.R_final[0])
    assert np.all(np.abs(est / np.diag(r_true) - 1) < 0.2), est
    assert res.counters["psd_r"][0] == 0  # PSD by construction: never floored


# --------------------------------------------------------------------------- fading factor


def fade(v, gamma, obs=None, first=False, rho=0.95, beta=1.0, r=0.1, hqh=0.0, hapah=1.0):
    """fading_factor on a batch (lambda_max = 10); scalars broadcast to (B,) or (B, q)."""
    v, gamma = np.asarray(v, float), np.asarray(gamma, float)
    bsz, q = gamma.shape
    per_run = [np.broadcast_to(np.asarray(c, float), (bsz,)) for c in (rho, beta, 10.0)]
    diag = [np.broadcast_to(np.asarray(c, float), (bsz, q)) for c in (r, hqh, hapah)]
    return fading_factor(v, gamma, obs, first, *per_run, *diag)


def test_fading_factor_hand_computed():
    # first update: V_1 = g^2, tr N = (1 - .1 - .2) + (4 - .1 - .3) = 4.3, tr M = .5 + .5
    v, lam = fade([[9.0, 9.0]], [[1.0, 2.0]], first=True, hqh=[[0.2, 0.3]], hapah=0.5)
    np.testing.assert_allclose(v, [[1.0, 4.0]])
    np.testing.assert_allclose(lam, [4.3])
    # recursion, rho = .5, row 2 missing in runs 2 and 3: V = (.5 * 2 + 1)/1.5 = 4/3 on row 1,
    # row 2 kept; run 2 (beta = 2): tr N = 4/3 - 2 * .1 - .2, tr M = .25 (row 2's 7 unused);
    # run 3 (beta = 1): tr N = 4/3 - .1 - .2, tr M = 1; run 1 (all rows): V = (.5 * 9 + g^2)/1.5,
    # tr N / tr M = (5.5/1.5 + 8.5/1.5 - .2 - .5)/.5 = 17.3 > lambda_max = 10: capped
    obs = np.array([[True, True], [True, False], [True, False]])
    v, lam = fade(
        [[9.0, 9.0], [2.0, 3.0], [2.0, 3.0]],
        [[1.0, 2.0], [1.0, 0.0], [1.0, 0.0]],
        obs,
        rho=0.5,
        beta=np.array([1.0, 2.0, 1.0]),
        hqh=[[0.2, 0.3], [0.2, 0.3], [0.2, 0.3]],
        hapah=[[0.25, 0.25], [0.25, 7.0], [1.0, 7.0]],
    )
    np.testing.assert_allclose(v, [[5.5 / 1.5, 8.5 / 1.5], [4 / 3, 3.0], [4 / 3, 3.0]])
    np.testing.assert_allclose(lam, [10.0, (4 / 3 - 0.4) / 0.25, 4 / 3 - 0.3])


def test_fading_factor_is_one_for_a_small_n_a_vanishing_m_or_no_observation():
    # tr N = 2 * (.01 - .1) < tr M: lambda = 1, not below
    assert fade([[0.0, 0.0]], [[0.1, 0.1]], first=True)[1].tolist() == [1.0]
    # tr M = 0 with a large tr N: lambda = 1 (no division)
    assert fade([[0.0, 0.0]], [[5.0, 5.0]], first=True, hapah=0.0)[1].tolist() == [1.0]
    # nothing observed: V kept, lambda = 1
    v, lam = fade([[2.0, 3.0]], [[0.0, 0.0]], np.zeros((1, 2), bool))
    np.testing.assert_array_equal(v, [[2.0, 3.0]])
    assert lam.tolist() == [1.0]


# --------------------------------------------------------------------------- Sage–Husa weight


def test_sage_husa_weight_constant_and_classical():
    alpha = np.array([0.05, 0.05, 0.05, 0.1])
    k = np.array([1, 2, 1000, 1])
    const = sage_husa_weight(alpha, k, "constant")
    np.testing.assert_array_equal(const, alpha)
    assert const is not alpha
    d = sage_husa_weight(alpha, k, "classical")
    # d_k = (1 - b)/(1 - b^(k+1)), b = 1 - alpha: d_1 = 0.05 / (1 - 0.95^2) = 0.05 / 0.0975
    np.testing.assert_allclose(d, [0.05 / 0.0975, 0.05 / 0.142625, 0.05, 0.1 / 0.19], rtol=1e-12)
    assert sage_husa_weight(0.05, np.array([0]), "classical")[0] == pytest.approx(1.0)


# --------------------------------------------------------------------------- PSD projection


def test_project_psd_leaves_psd_alone_and_floors_the_rest():
    rng = np.random.default_rng(5)
    v = orthogonal(3, rng)
    l_mat = rng.standard_normal((3, 3))
    good = l_mat @ l_mat.T + np.eye(3)
    good = 0.5 * (good + good.T)
    bad = (v * np.array([3.0, 1.0, -1.0])) @ v.T
    stack = np.stack([good, bad, good + 0.1 * (l_mat - l_mat.T)])  # the third: asymmetric
    out, changed = project_psd(stack, 1e-3)
    assert changed.tolist() == [False, True, False]
    np.testing.assert_array_equal(out[0], good)  # bit for bit
    np.testing.assert_array_equal(out[2], out[2].T)
    np.testing.assert_allclose(out[2], good, rtol=1e-15)
    floor = 1e-3 * np.trace(bad) / 3  # eps tr / n = 1e-3
    np.testing.assert_allclose(np.linalg.eigvalsh(out[1]), [floor, 1.0, 3.0], atol=1e-14)
    np.testing.assert_allclose(out[1], out[1].T, rtol=0, atol=4 * np.finfo(float).eps)
    # the reference's projection agrees
    ref, was = floor_eigenvalues(bad, 1e-3)
    assert was
    np.testing.assert_allclose(ref, out[1], atol=1e-14)


def test_project_psd_output_is_exactly_symmetric_after_a_projection():
    v = orthogonal(3, np.random.default_rng(5))
    out, changed = project_psd(((v * np.array([3.0, 1.0, -1.0])) @ v.T)[None], 1e-3)
    assert changed[0]
    np.testing.assert_array_equal(out[0], out[0].T)


def test_project_psd_floor_is_relative_and_absolute_for_a_trace_below_zero():
    v = orthogonal(2, np.random.default_rng(6))
    eps = 1e-2
    just_above = (v * np.array([1.0, 0.02])) @ v.T  # floor = 1e-2 * 1.02 / 2 = 0.0051
    just_below = (v * np.array([1.0, 0.004])) @ v.T
    out, changed = project_psd(np.stack([just_above, just_below, -np.eye(2)]), eps)
    assert changed.tolist() == [False, True, True]
    np.testing.assert_allclose(np.linalg.eigvalsh(out[1]), [eps * 1.004 / 2, 1.0], rtol=1e-12)
    np.testing.assert_allclose(out[2], eps * 1e-12 * np.eye(2), rtol=1e-12)


def test_project_psd_sends_only_matrices_below_the_floor_to_the_eigendecomposition(monkeypatch):
    # the Cholesky test must pass every matrix whose eigenvalues are all above the floor,
    # including ones symmetric only to rounding (A P A^T) and ones just above the floor
    seen = []
    eigh = np.linalg.eigh
    monkeypatch.setattr(np.linalg, "eigh", lambda a: seen.append(a.shape) or eigh(a))
    rng = np.random.default_rng(9)
    eps, n = 1e-3, 6
    a = np.eye(n) + 0.2 * rng.standard_normal((n, n))
    apa = a @ np.diag(np.arange(1.0, n + 1)) @ a.T
    assert not np.array_equal(apa, apa.T)  # symmetric to rounding only
    v = orthogonal(n, rng)
    lam = np.array([5.0, 3.0, 2.0, 1.0, 0.5, 0.0])
    lam[-1] = 1.01 * eps * lam.sum() / n / (1 - 1.01 * eps / n)  # 1 % above eps tr / n
    near = (v * lam) @ v.T
    assert np.linalg.eigvalsh(near)[0] > eps * np.trace(near) / n
    pd = [np.eye(n), apa, near, np.diag(np.arange(1.0, n + 1))]
    stack = np.stack(pd)
    out, changed = project_psd(stack, eps)
    assert seen == [] and not changed.any()
    np.testing.assert_array_equal(out, 0.5 * (stack + stack.transpose(0, 2, 1)))  # bit for bit
    out1, changed1 = project_psd(stack[:1], np.array([eps]))  # one run, eps per run
    assert seen == [] and not changed1.any()
    # one matrix below the floor among them: only it is decomposed, the rest stay bit for bit
    low = (v * np.array([5.0, 3.0, 2.0, 1.0, 0.5, 1e-6])) @ v.T
    out, changed = project_psd(np.stack([*pd[:2], low, *pd[2:]]), eps)
    assert seen == [(1, n, n)] and changed.tolist() == [False, False, True, False, False]
    np.testing.assert_array_equal(out[[0, 1, 3, 4]], 0.5 * (stack + stack.transpose(0, 2, 1)))


# --------------------------------------------------------------------------- forecast monitor


def test_forecast_monitor_exact_model_gives_zero_after_the_first_horizon():
    a, b = stable(3, 1, seed=7)
    h = np.eye(3)[:2]
    rng = np.random.default_rng(8)
    u = rng.standard_normal((30, 1))
    x = np.zeros((31, 3))
    x[0] = rng.standard_normal(3)
    for k in range(30):
        x[k + 1] = a @ x[k] + b @ u[k]
    mon = ForecastMonitor(1, 3, h=5, avg=4)
    errors = []
    for k in range(30):
        errors.append(mon.step(x[k][None], a[None], b[None], u[k][None], (h @ x[k + 1])[None], h))
    assert np.isnan(errors[:4]).all()
    assert np.max(np.abs(errors[4:])) < 1e-13


def test_forecast_monitor_hand_computed_with_per_run_h_and_a_missing_measurement():
    # x_k+1 = 0.5 x_k, h = 2 steps, trailing mean of the last 2 completed forecasts.
    # run 0 (H = 1): the forecast from x^_0 = 4 predicts 2, 1 against y_1, y_2 = 2, 2:
    #   e_0 = sqrt((0 + 1)/8); from x^_1 = 2: 1, .5 vs 2, 1: e_1 = sqrt(1.25/5) = .5;
    #   from x^_2 = 0: 0, 0 vs 1, 1: e_2 = 1.
    # run 1: H = 2 and y doubled, the same errors (a wrong, shared H would not give them).
    # run 2: y_2 missing: e_0 = 0 (one step, exact), e_1 = sqrt(.25/1) = .5, e_2 = 1.
    xhat = np.array([4.0, 2.0, 0.0, 2.0])
    y = np.array([[2.0, 2.0, 1.0, 1.0], [4.0, 4.0, 2.0, 2.0], [2.0, np.nan, 1.0, 1.0]])
    hmat = np.array([1.0, 2.0, 1.0]).reshape(3, 1, 1)
    mon = ForecastMonitor(3, 1, h=2, avg=2)
    a, b = np.full((3, 1, 1), 0.5), np.zeros((3, 1, 1))
    out = np.array(
        [
            mon.step(np.full((3, 1), xhat[k]), a, b, np.zeros((3, 1)), y[:, k, None], hmat)
            for k in range(4)
        ]
    )
    e0 = np.sqrt(1 / 8)
    np.testing.assert_allclose(out[1:, 0], [e0, (e0 + 0.5) / 2, 0.75], rtol=1e-12)
    np.testing.assert_allclose(out[1:, 1], out[1:, 0], rtol=1e-12)
    np.testing.assert_allclose(out[1:, 2], [0.0, 0.25, 0.75], rtol=1e-12, atol=1e-15)
    assert np.isnan(out[0]).all()

"""The adaptive filter (noise scales by recursive maximum likelihood) on synthetic systems.

Lightly damped oscillators sampled at 40 Hz (the platform modes' kind of dynamics), the full
state measured with white noise: the noise scales must find a known step in Q or in R (within
20 % of the true factor), beat the plain KF clearly after the step, and cost nothing where the
nominal Q_0 and R_0 are right. The score the filter climbs is checked against a finite
difference of the innovation log-likelihood.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from workbench.filters import PRESETS, AdaptiveKalmanFilter, run_filters
from workbench.models.source import FixedModel

DT = 0.025
STEPS = 12_000
CHANGE = STEPS // 3


def oscillators(periods=(20.0, 7.0, 4.0), zeta=0.05):
    """(A, Q) of independent oscillators driven by white acceleration (DWNA Q per mode)."""
    n = 2 * len(periods)
    a, q = np.zeros((n, n)), np.zeros((n, n))
    for i, period in enumerate(periods):
        w = 2 * np.pi / period
        c = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
        s = slice(2 * i, 2 * i + 2)
        a[s, s] = expm(c * DT)
        q[s, s] = w**2 * np.array([[DT**3 / 3, DT**2 / 2], [DT**2 / 2, DT]])
    return a, q


def simulate(a, q, r, q_factor, r_factor, seed):
    """States and measurements; Q and R multiplied by the factors from step CHANGE on."""
    rng = np.random.default_rng(seed)
    n = a.shape[0]
    lq = np.linalg.cholesky(q)
    x, y = np.zeros((STEPS, n)), np.zeros((STEPS, n))
    for k in range(1, STEPS):
        fq, fr = (q_factor, r_factor) if k >= CHANGE else (1.0, 1.0)
        x[k] = a @ x[k - 1] + np.sqrt(fq) * lq @ rng.standard_normal(n)
        y[k] = x[k] + np.sqrt(fr * r) * rng.standard_normal(n)
    return x, y


@pytest.fixture(scope="module")
def runs():
    """KF and adaptive on three records: stationary, Q x 4 and R x 4 at CHANGE."""
    a, q = oscillators()
    n = a.shape[0]
    r = 0.01 * np.diag(np.linalg.solve(np.eye(n * n) - np.kron(a, a), q.ravel()).reshape(n, n))
    cases = {"stationary": (1.0, 1.0), "Q x 4": (4.0, 1.0), "R x 4": (1.0, 4.0)}
    data = [simulate(a, q, r, fq, fr, seed) for seed, (fq, fr) in enumerate(cases.values())]
    xs, ys = np.stack([d[0] for d in data]), np.stack([d[1] for d in data])
    settings = [PRESETS["kf"], PRESETS["adaptive"]] * len(cases)
    b = len(settings)
    res = run_filters(
        ys,
        np.zeros((len(cases), STEPS, 1)),
        np.eye(n),
        settings,
        FixedModel(a, np.zeros((n, 1))),
        x0=np.zeros((b, n)),
        p0=np.repeat(np.eye(n)[None], b, 0),
        q0=np.repeat(q[None], b, 0),
        r0=np.repeat(np.diag(r)[None], b, 0),
        start=1,
        dt=DT,
        rows=np.repeat(np.arange(len(cases)), 2),
    )
    err = res.x_post[:, 1:] - xs[np.repeat(np.arange(len(cases)), 2), 1:]
    after = np.sqrt(np.mean(err[:, CHANGE:] ** 2, axis=(1, 2)))
    out = {}
    for j, (name, factors) in enumerate(cases.items()):
        kf, ad = 2 * j, 2 * j + 1
        last = slice(-(STEPS // 3), None)  # the converged level: mean over the last third
        out[name] = {
            "factors": factors,
            "ratio": after[ad] / after[kf],
            "s_q": res.q_scale[ad, last].mean(),
            "s_r": res.r_scale[ad, last].mean(),
            "kf_scales": (res.q_scale[kf], res.r_scale[kf]),
        }
    return out


@pytest.mark.parametrize("case", ["Q x 4", "R x 4"])
def test_the_noise_scales_find_a_step_in_q_or_r_within_20_percent(runs, case):
    c = runs[case]
    fq, fr = c["factors"]
    assert c["s_q"] == pytest.approx(fq, rel=0.2)
    assert c["s_r"] == pytest.approx(fr, rel=0.2)
    assert c["ratio"] < 0.95  # clearly better than the KF with the old noise after the step


def test_no_worse_than_the_kf_where_the_nominal_noise_is_right(runs):
    c = runs["stationary"]
    assert c["ratio"] < 1.01
    assert c["s_q"] == pytest.approx(1.0, rel=0.2) and c["s_r"] == pytest.approx(1.0, rel=0.2)
    sq, sr = c["kf_scales"]
    assert np.all(sq == 1.0) and np.all(sr == 1.0)  # the plain KF has no scales


def _log_likelihood(a, q, r, y):
    """Innovation log-likelihood (without the constant) of the plain reference KF."""
    f = AdaptiveKalmanFilter(a, np.zeros((a.shape[0], 1)), np.eye(a.shape[0]), PRESETS["kf"])
    f.Q, f.R = q.copy(), r.copy()
    total = 0.0
    for yk in y:
        f.predict()
        f.update(yk)
        total -= 0.5 * (np.linalg.slogdet(f.S)[1] + f.nis)
    return total


def test_the_score_is_the_gradient_of_the_innovation_likelihood():
    a, q = oscillators(periods=(5.0, 2.0))
    rng = np.random.default_rng(7)
    y = rng.standard_normal((300, 4)) * 0.3
    r = 0.05 * np.eye(4)
    # a step weight of 1e-300 keeps theta at 0: the summed score is the gradient at Q_0, R_0
    ad = PRESETS["adaptive"].__class__(**{**PRESETS["adaptive"].to_dict(), "scale_alpha": 1e-300})
    f = AdaptiveKalmanFilter(a, np.zeros((4, 1)), np.eye(4), ad, Q0=q, R0=r)
    score = np.zeros(2)
    for yk in y:
        f.predict()
        f.update(yk)
        score += f.score
    eps = 1e-5
    for i, (dq, dr) in enumerate(((1.0, 0.0), (0.0, 1.0))):
        up = _log_likelihood(a, q * np.exp(eps * dq), r * np.exp(eps * dr), y)
        down = _log_likelihood(a, q * np.exp(-eps * dq), r * np.exp(-eps * dr), y)
        assert score[i] == pytest.approx((up - down) / (2 * eps), rel=1e-5)

"""The simulator's linearisation and the physics-KF baseline (oracle and causal)."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.baselines import PhysicsBaseline, PhysicsSettings, physics_estimates
from workbench.baselines.inputs import ExcitationFilter, wiener_fir
from workbench.data import (
    STATES,
    OpenFASTSource,
    get_case,
    get_sample,
    load_record,
    load_sample,
    state_matrix,
)
from workbench.data.simulate import SimulatorParams
from workbench.data.simulate.linear import linearize, physics_inputs, with_drag
from workbench.data.sources import simulator_model
from workbench.errors import ConfigError
from workbench.estimate import BaselineSettings, EstimationConfig, estimate
from workbench.filters.steady import riccati_doubling, run_steady_state, steady_state_gain


@pytest.fixture(scope="module")
def model():
    return simulator_model(SimulatorParams())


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
    off = estimate(
        "S13",
        EstimationConfig(
            keep_series=False, baseline=BaselineSettings(physics=False), segment_s=10.0
        ),
    )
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


# --- the physics baseline (workbench.baselines): oracle, causal variant, speed-ups -------------

#: RMSE (8 displacements, scaled) of the earlier baseline (workbench.estimate, before the move),
#: default sensors; BLAS threading moves the last digits (QZ Riccati solution), hence rtol 1e-8.
EARLIER_RMSE = {"S5": 0.046398543686988515, "S13": 0.075927971376665}


def _scaler(rec, measured=STATES):
    """The experiment's scaler (estimate._prepare): the segment's noisy measurements."""
    seg = rec["in_segment"].values.astype(bool)
    x, y = state_matrix(rec, "truth"), state_matrix(rec, "measurement")
    m = np.array([s in measured for s in STATES])
    mean, std = x[seg].mean(axis=0), x[seg].std(axis=0)
    mean[m] = np.nanmean(y[seg][:, m], axis=0)
    std[m] = np.nanstd(y[seg][:, m], axis=0)
    return mean, std


def _rmse(est, rec, mean, std):
    seg = rec["in_segment"].values.astype(bool)
    xs = (state_matrix(rec, "truth")[seg] - mean) / std
    return float(np.sqrt(np.mean((est[:, :8] - xs[:, :8]) ** 2)))


@pytest.fixture(scope="module")
def s5():
    rec = load_sample("S5", span="record")
    return rec, *_scaler(rec)


@pytest.mark.parametrize("sample", ["S5", "S13"])
def test_oracle_reproduces_the_earlier_numbers(sample, s5):
    rec, mean, std = s5 if sample == "S5" else (load_sample(sample, span="record"), None, None)
    if mean is None:
        mean, std = _scaler(rec)
    est = physics_estimates(
        rec,
        mean=mean,
        std=std,
        measured=STATES,
        settings=PhysicsSettings.exact(),
        tp=get_case(get_sample(sample).dlc).tp,
        causal=False,
    )
    assert _rmse(est, rec, mean, std) == pytest.approx(EARLIER_RMSE[sample], rel=1e-8)


def test_causal_estimates_do_not_see_the_future(s5):
    rec, mean, std = s5
    k0 = int(np.argmax(rec["in_segment"].values))
    cut = k0 + 800  # change every signal from 20 s into the segment on
    later = rec.copy(deep=True)
    rng = np.random.default_rng(7)
    for name in ["Wave1Elev", "Wind1VelX", *[f"{s}_meas" for s in STATES]]:
        later[name].values[cut:] += rng.standard_normal(rec.sizes["time"] - cut)
    base = PhysicsBaseline()
    kw = dict(mean=mean, std=std, measured=STATES, tp=10.0)
    for causal in (True, False):
        a = base.estimates(rec, causal=causal, **kw)[:800]
        b = base.estimates(later, causal=causal, **kw)[:800]
        assert np.array_equal(a, b) == causal  # the oracle's inputs look ahead


def test_causal_baseline_is_close_to_the_oracle_on_builtin_data(s5):
    rec, mean, std = s5
    seg = rec["in_segment"].values.astype(bool)
    meas = _rmse((state_matrix(rec, "measurement")[seg] - mean) / std, rec, mean, std)
    base = PhysicsBaseline()
    kw = dict(mean=mean, std=std, measured=STATES, tp=10.0)
    causal = _rmse(base.estimates(rec, causal=True, **kw), rec, mean, std) / meas
    oracle = _rmse(base.estimates(rec, causal=False, **kw), rec, mean, std) / meas
    assert oracle < causal < 0.15  # measured: 0.103 and 0.128


def test_cached_linearisations_give_the_same_estimates(s5):
    rec, mean, std = s5
    kw = dict(mean=mean, std=std, measured=STATES, tp=10.0)
    base = PhysicsBaseline()
    first = base.estimates(rec, **kw)
    again = base.estimates(rec, **kw)
    assert (base.misses, base.hits) == (1, 1)
    assert np.array_equal(first, again)
    assert np.array_equal(first, physics_estimates(rec, **kw))


def test_with_drag_equals_linearising_with_the_drag(model):
    vstd = np.array([0.3, 0.01, 0.1, 1e-3, 0.01, 1e-3])
    ref = linearize(model, 10.0, velocity_std=vstd)
    got = with_drag(linearize(model, 10.0), model, vstd)
    np.testing.assert_allclose(got.A, ref.A, atol=1e-9 * np.abs(ref.A).max())
    np.testing.assert_allclose(got.B, ref.B, atol=1e-9 * np.abs(ref.B).max())


def test_riccati_doubling_agrees_with_qz_and_reports_failure():
    rng = np.random.default_rng(1)
    n, m = 12, 4
    a = 0.95 * np.linalg.qr(rng.standard_normal((n, n)))[0]
    c = rng.standard_normal((m, n))
    q, r = 0.05 * np.eye(n), 0.3 * np.eye(m)
    np.testing.assert_allclose(
        steady_state_gain(a, c, q, r, method="doubling"), steady_state_gain(a, c, q, r), rtol=1e-8
    )
    unstable_unseen = np.diag([1.2, 0.5])  # an unstable mode no output sees: no solution
    assert riccati_doubling(unstable_unseen, np.array([[0.0, 1.0]]), np.eye(2), np.eye(1)) is None


def test_wiener_fir_recovers_a_causal_target():
    n, lag = 4096, 10  # target: the input delayed by 10 steps, a causal filter
    f = np.fft.rfftfreq(n, 0.025)
    s = 1.0 / (1.0 + (f / 2.0) ** 2)  # broadband: the delay is identifiable
    g = np.exp(-2j * np.pi * f * lag * 0.025)
    taps, err = wiener_fir(s, (g * s)[:, None], n, 40, ridge=1e-9)
    assert np.argmax(np.abs(taps[:, 0])) == lag
    assert err[0] < 1e-6 * s.sum()


@pytest.mark.parametrize("sample", ["S1", "S5"])
def test_excitation_filter_errs_as_designed(sample, model):
    rec = load_sample(sample, span="record")
    seg = rec["in_segment"].values.astype(bool)
    k0 = int(np.argmax(seg))
    wave = rec["Wave1Elev"].values
    truth, _ = physics_inputs(model, wave, rec["Wind1VelX"].values)  # the simulator's force
    wf = ExcitationFilter.design(wave[k0 - 12000 : k0])  # the 300 s before the segment
    dof = [0, 2, 4]  # surge, heave, pitch: the excited DOFs at heading 0
    err = wf.apply(wave)[seg][:, dof] - truth[seg][:, dof]
    got = np.sqrt((err**2).mean(axis=0)) / truth[seg][:, dof].std(axis=0)
    expected = wf.relative_error()[dof]
    if sample == "S1":  # a regular wave is predictable: nearly exact
        assert np.all(got < 0.02) and np.all(expected < 0.02)
    else:  # JONSWAP: 15-25 % error, as the design expects
        assert np.all((got > 0.5 * expected) & (got < 1.5 * expected))


def test_physics_settings_refuse_bad_values():
    with pytest.raises(ConfigError, match="warmup_s"):
        PhysicsSettings(warmup_s=0)
    with pytest.raises(ConfigError, match="riccati"):
        PhysicsSettings(riccati="newton")
    with pytest.raises(ConfigError, match="unknown measured"):
        PhysicsBaseline().estimates(
            load_sample("S1", span="record"), mean=np.zeros(16), std=np.ones(16), measured=("x",)
        )


@pytest.mark.shared
def test_physics_baseline_on_openfast_records(shared_openfast):
    """The simulator's linearisation on a real OpenFAST run: worse than on its own data, still
    far better than the raw measurement (S5: causal 0.22, oracle 0.38 of its RMSE)."""
    rec = load_sample("S5", source=OpenFASTSource(shared_openfast), span="record")
    mean, std = _scaler(rec)
    seg = rec["in_segment"].values.astype(bool)
    meas = _rmse((state_matrix(rec, "measurement")[seg] - mean) / std, rec, mean, std)
    zero = _rmse(np.zeros((int(seg.sum()), 16)), rec, mean, std)  # the segment mean
    base = PhysicsBaseline()
    kw = dict(mean=mean, std=std, measured=STATES, current=0.0, tp=10.0)
    for causal, bound in ((True, 0.35), (False, 0.5)):
        est = base.estimates(rec, causal=causal, **kw)
        assert np.isfinite(est).all()
        got = _rmse(est, rec, mean, std)
        assert got < zero and got / meas < bound


def test_the_physics_model_is_a_model_source_for_the_adaptive_filters(s5):
    # the steady-state physics KF is the plain KF on PhysicsBaseline.model() started at the
    # Riccati solution: the same estimates through the batched engine and its D term
    from scipy.linalg import solve_discrete_are

    from workbench.filters import PRESETS, run_filters

    rec, mean, std = s5
    base = PhysicsBaseline(settings=PhysicsSettings(riccati="qz", warmup_s=100.0))
    kw = dict(mean=mean, std=std, measured=STATES, tp=10.0)
    ref = base.estimates(rec, **kw)
    pm = base.physics_model(rec, **kw)
    src = pm.source
    p_prior = solve_discrete_are(src.a.T, src.h.T, pm.Q, pm.R)
    gain = np.linalg.solve(src.h @ p_prior @ src.h.T + pm.R, src.h @ p_prior).T
    ikh = np.eye(src.a.shape[0]) - gain @ src.h
    p_post = ikh @ p_prior @ ikh.T + gain @ pm.R @ gain.T
    res = run_filters(
        pm.y[None],
        pm.w[None],
        src.h,
        [PRESETS["kf"]],
        src,
        x0=np.zeros((1, src.a.shape[0])),
        p0=p_post[None],
        q0=pm.Q[None],
        r0=pm.R[None],
        start=pm.start + 1,
        dt=0.025,
        first=int(np.argmax(pm.segment)),
    )
    steps = np.nonzero(pm.segment)[0]
    got = pm.outputs(res.x_post[0, steps - res.first], steps)
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-8)

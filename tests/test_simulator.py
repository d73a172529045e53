"""Checks of the built-in simulator's physics (issue: simulator checks)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.signal import find_peaks

from workbench.data import get_case, load_record
from workbench.data.cases import LoadCase, iec_jonswap_gamma
from workbench.data.simulate import SimulationOptions, SimulatorParams
from workbench.data.simulate.params import NATURAL_PERIOD_TARGETS
from workbench.data.simulate.waves import jonswap, synthesize, wave_components
from workbench.data.simulate.wind import hub_wind, kaimal, turbulence_sigma
from workbench.data.sources import simulator_model
from workbench.errors import ConfigError

TARGETS = {k: v for k, v in NATURAL_PERIOD_TARGETS.items() if k != "tower"}


@pytest.fixture(scope="module")
def model():
    return simulator_model(SimulatorParams())


@pytest.fixture(scope="module")
def modes(model):
    return {m["dof"]: m for m in model.natural_modes()}


@pytest.mark.parametrize("dof", list(TARGETS))
def test_natural_periods_within_targets(modes, dof):
    lo, hi = TARGETS[dof]
    assert lo <= modes[dof]["period"] <= hi, modes[dof]


def test_tower_frequency_within_10_percent(modes):
    assert abs(modes["tower"]["frequency_hz"] / 0.53 - 1) <= 0.10, modes["tower"]


@pytest.mark.parametrize("hs,tp", [(5, 10), (1.54, 7.65), (3, 6), (7, 10)])
def test_jonswap_integrates_to_hs2_over_16(hs, tp):
    w = np.linspace(1e-3, 40.0, 400_000)
    s = jonswap(w, hs, tp, iec_jonswap_gamma(hs, tp))
    m0 = np.trapezoid(s, w)
    assert abs(m0 / (hs**2 / 16) - 1) < 0.02


def test_jonswap_rejects_bad_parameters():
    with pytest.raises(ConfigError, match="positive Hs"):
        jonswap(np.array([1.0]), -1.0, 10.0, 1.0)


def test_regular_wave_elevation_std():
    rec = load_record("DLC1")
    eta = rec["Wave1Elev"].sel(time=slice(200, None)).values  # after the smooth start
    assert abs(eta.std() / (5.0 / (2 * np.sqrt(2))) - 1) < 0.01


def test_irregular_wave_elevation_variance_matches_spectrum():
    n, w, c = wave_components(
        "jonswap", 5.0, 10.0, iec_jonswap_gamma(5, 10), 1800.0, 0.025, 2, (0.11, 3.2)
    )
    eta = synthesize(w, c, n)
    assert abs(eta.var() / (5.0**2 / 16) - 1) < 0.03  # band-limited to 0.11-3.2 rad/s


def test_kaimal_std_matches_requested_turbulence_over_long_record():
    u = hub_wind("turbulent", 10.0, 0.08, None, 6 * 3600.0, 0.025, seed=11)
    assert abs(u.mean() - 10.0) < 0.05
    assert abs(u.std() / 0.8 - 1) < 0.10


def test_kaimal_spectrum_and_iec_ntm():
    f = np.linspace(1e-6, 200.0, 2_000_000)
    assert abs(np.trapezoid(kaimal(f, 10.0, 1.0), f) - 1.0) < 0.02
    assert turbulence_sigma(10.0, "B") == pytest.approx(0.14 * (0.75 * 10 + 5.6))
    with pytest.raises(ConfigError, match="IEC turbulence class"):
        turbulence_sigma(10.0, "Z")


def test_ramp_wind_follows_the_fitted_line():
    case = get_case("DLC5")
    u = hub_wind(case.wind, case.wind_mean, case.turbulence, case.ramp, 1800.0, 0.025, seed=5)
    t = np.arange(u.size) * 0.025
    slope = np.polyfit(t, u, 1)[0]
    assert slope < 0  # DLC5 falls, per the paper's window means
    win = (t >= 1685) & (t < 1725)
    assert abs(u[win].mean() - 6.29) < 0.15  # the paper's S17 window mean


def test_dlc1_heave_dominant_frequency_is_the_wave_frequency():
    rec = load_record("DLC1")
    z = rec["PtfmHeave"].sel(time=slice(200, None)).values
    z = z - z.mean()
    nfft = 16 * z.size
    spec = np.abs(np.fft.rfft(z * np.hanning(z.size), nfft))
    w = 2 * np.pi * np.fft.rfftfreq(nfft, 0.025)
    k = int(np.argmax(spec[1:])) + 1
    assert abs(w[k] / 0.628 - 1) < 0.01


def _free_decay(model, dof: int, offset: float, duration: float):
    case = LoadCase("decay", "free decay", "still", 1.0, 1.0, "steady", duration=duration)
    opts = SimulationOptions(
        aero=False,
        waves=False,
        quadratic_drag=False,
        ramp_s=0.0,
        initial_offset=tuple(offset if j == dof else 0.0 for j in range(7)),
    )
    r = model.simulate(case, opts)
    return r["time"], r["q"][:, dof]


def _log_decrement_damping(x: np.ndarray) -> float:
    peaks, _ = find_peaks(x)
    a = x[peaks]
    a = a[a > 0]
    delta = np.polyfit(np.arange(a.size), np.log(a), 1)[0] * -1
    return delta / np.sqrt(4 * np.pi**2 + delta**2)


def test_heave_free_decay_matches_claimed_damping(model, modes):
    t, z = _free_decay(model, 2, 1.0, 600.0)
    z = z - z[-2000:].mean()
    zeta = _log_decrement_damping(z)
    claimed = modes["heave"]["damping_ratio"]
    assert claimed > 0
    assert abs(zeta / claimed - 1) < 0.15, (zeta, claimed)
    period = np.diff(t[find_peaks(z)[0]]).mean()
    assert abs(period / modes["heave"]["period"] - 1) < 0.02


def test_tower_free_decay_matches_claimed_damping(model, modes):
    t, eta = _free_decay(model, 6, 0.3, 60.0)
    # remove the slow platform motion the release also excites (pitch period ~28 s)
    slow = np.convolve(eta, np.ones(77) / 77, mode="same")  # one tower period ~1.93 s
    x = (eta - slow)[200:-200]
    zeta = _log_decrement_damping(x)
    claimed = modes["tower"]["damping_ratio"]
    assert abs(zeta / claimed - 1) < 0.15, (zeta, claimed)


def test_simulation_is_deterministic_for_a_seed(model):
    case = dataclasses.replace(get_case("DLC2"), duration=120.0)
    a = model.simulate(case)
    b = model.simulate(case)
    c = model.simulate(dataclasses.replace(case, wave_seed=99))
    np.testing.assert_array_equal(a["q"], b["q"])
    assert np.abs(a["q"][:, 2] - c["q"][:, 2]).max() > 1e-3


def test_steady_operating_point_is_of_the_order_of_openfast(model):
    # iea15_volturnus.md: mean surge/pitch "of the same order" as the references (OpenFAST DLC1:
    # surge 20.08 m, pitch 4.20 deg, TTDspFA 0.339 m, rotor 7.01 rpm); reported, not tuned.
    st = model.steady_state(10.0)
    assert 10.0 < st["q"][0] < 40.0
    assert 2.0 < np.rad2deg(st["q"][4]) < 8.0
    assert 0.15 < st["q"][6] < 0.7
    assert 6.0 < st["omega"] * 30 / np.pi < 7.6


@pytest.mark.parametrize("dt", [0.0, -0.025, float("nan")])
def test_non_positive_time_step_is_rejected(dt):
    with pytest.raises(ConfigError, match="time step dt must be positive"):
        SimulationOptions(dt=dt)


def test_records_need_the_40_hz_step():
    from workbench.data.simulate import simulate_record

    with pytest.raises(ConfigError, match="must be 0.025 s"):
        simulate_record(get_case("DLC1"), options=SimulationOptions(dt=0.05))

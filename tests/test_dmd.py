"""DMD, modal table, frequency check and Hankel DMD (identification issue, points 1, 2, 4, 7)."""

from __future__ import annotations

import numpy as np
import pytest
from pydmd import DMD

from workbench.errors import ConfigError, DataError
from workbench.models import fit_dmd, modal_table, select_rank
from workbench.models.frequency import fft_peak, frequency_check, welch_peak
from workbench.models.hankel import fit_hankel_dmd

DT = 0.025
# (omega_n rad/s, zeta): platform-like and tower-like modes
MODES = [(0.628, 0.02), (1.9, 0.05), (3.355, 0.01)]


def damped_record(n_ch=8, steps=2000, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * DT
    x = np.zeros((n_ch, steps))
    s_true = []
    for wn, z in MODES:
        s = complex(-z * wn, wn * np.sqrt(1 - z**2))
        s_true.append(s)
        v = rng.standard_normal(n_ch) + 1j * rng.standard_normal(n_ch)
        x += np.real(v[:, None] * np.exp(s * t)[None, :])
    return x, np.array(s_true)


def test_frequencies_and_damping_recovered_to_1e_6():
    x, s_true = damped_record()
    res = fit_dmd(x, DT, rank=6)
    tab = res.table
    assert len(tab) == 3 and res.rank == 6
    for s in s_true:
        k = int(np.argmin(np.abs(tab.s - s)))
        wd, zeta = s.imag, -s.real / abs(s)
        assert abs(tab.omega[k] / wd - 1) < 1e-6
        assert abs(tab.zeta[k] / zeta - 1) < 1e-6
        assert abs(tab.freq[k] - wd / (2 * np.pi)) < 1e-6 * wd
        assert tab.stable[k]
    # the paper's damping is zeta / sqrt(1 - zeta^2): equal to ours for light damping
    np.testing.assert_allclose(tab.zeta_paper, tab.zeta / np.sqrt(1 - tab.zeta**2), rtol=1e-9)


@pytest.mark.filterwarnings("ignore:Input data condition number:UserWarning")
def test_agrees_with_pydmd_eigenvalues_but_not_its_growth_rate():
    x, s_true = damped_record()
    res = fit_dmd(x, DT, rank=6)
    ref = DMD(svd_rank=6, exact=True)
    ref.fit(x)
    ref.original_time["dt"] = DT
    ours = np.sort_complex(np.log(res.eigs) / DT)
    np.testing.assert_allclose(ours, np.sort_complex(np.log(ref.eigs) / DT), rtol=1e-10)
    # PyDMD's frequency (cycles per unit time with dt set) matches ours
    np.testing.assert_allclose(
        np.sort(np.abs(ref.frequency)), np.sort(np.r_[res.table.freq, res.table.freq]), rtol=1e-9
    )
    # PyDMD's growth_rate is Re(lambda)/dt, not Re(ln lambda)/dt = -zeta omega_n
    k = int(np.argmax(res.table.s.imag))
    assert abs(res.table.s[k].real - s_true[2].real) < 1e-6 * abs(s_true[2])
    pydmd_growth = (ref.eigs.real / DT)[np.argmin(np.abs(ref.eigs - res.table.eig[k]))]
    assert abs(pydmd_growth - res.table.s[k].real) > 1.0  # ~ (cos(w dt) - 1)/dt: wrong


@pytest.mark.filterwarnings("ignore:Input data condition number:UserWarning")
@pytest.mark.parametrize("rank", [3, 6, 8])
def test_the_numpy_dmd_equals_pydmd_exact_dmd(rank):
    x, _ = damped_record()
    x = x + 1e-4 * np.random.default_rng(rank).standard_normal(x.shape)
    res = fit_dmd(x, DT, rank=rank)
    ref = DMD(svd_rank=rank, exact=True).fit(x)
    assert res.rank == rank and ref.eigs.size == rank
    order = [int(np.argmin(np.abs(ref.eigs - e))) for e in res.eigs]  # same eigenvalue, each once
    assert sorted(order) == list(range(rank))
    np.testing.assert_allclose(res.eigs, ref.eigs[order], rtol=1e-10)
    # modes are eigenvectors up to a factor; the reconstruction b_i phi_i is not
    ours, theirs = res.modes * res.amplitudes, ref.modes[:, order] * ref.amplitudes[order]
    np.testing.assert_allclose(ours, theirs, atol=1e-9 * np.abs(theirs).max())


@pytest.mark.parametrize(
    ("n", "nperseg", "nfft"), [(4000, 400, None), (4001, 333, 1603), (900, 2000, None)]
)
def test_welch_equals_scipy(n, nperseg, nfft):
    import warnings

    from scipy.signal import welch as scipy_welch

    from workbench.models.frequency import welch

    x = np.random.default_rng(n).standard_normal(n).cumsum() + 3.0
    f, p = welch(x, 40.0, nperseg, nfft)
    with warnings.catch_warnings():  # scipy says so when it shortens the segment to the record
        warnings.simplefilter("ignore", UserWarning)
        f_ref, p_ref = scipy_welch(x, fs=40.0, nperseg=nperseg, nfft=nfft)
    np.testing.assert_array_equal(f, f_ref)
    np.testing.assert_allclose(p, p_ref, rtol=1e-12, atol=1e-14 * p_ref.max())


def test_energy_rank_rule_and_curve():
    x, _ = damped_record()
    x = x + 1e-3 * np.random.default_rng(5).standard_normal(x.shape)
    res = fit_dmd(x, DT, rank=0.95)
    sig = np.linalg.svd(x[:, :-1], compute_uv=False)
    energy = np.cumsum(sig**2) / np.sum(sig**2)
    r = int(np.argmax(energy >= 0.95)) + 1
    assert res.rank == r == select_rank(sig, 0.95)
    np.testing.assert_allclose(res.energy, energy)
    from pydmd.utils import compute_rank

    assert compute_rank(x[:, :-1], 0.95) == r


def test_modal_reconstruction_reproduces_the_record():
    x, _ = damped_record()
    res = fit_dmd(x, DT, rank=6)
    np.testing.assert_allclose(res.reconstruct(x.shape[1]), x, atol=1e-8 * np.abs(x).max())


def test_modal_table_lists_conjugate_pairs_once_and_real_modes():
    eigs = np.array([0.9 + 0.1j, 0.9 - 0.1j, 0.5, 1.01])
    tab = modal_table(eigs, DT, amplitudes=[1, 1, 3, 2])
    assert len(tab) == 3
    assert list(tab.amplitude) == [3, 2, 1]
    assert tab.omega[0] == 0 and np.isnan(tab.zeta_paper[0]) and tab.zeta[0] == pytest.approx(1.0)
    assert not tab.stable[1] and tab.stable[0]
    ds = tab.to_dataset()
    assert ds.sizes["mode"] == 3 and ds["omega"].attrs["units"] == "rad/s"


def test_frequency_check_finds_a_known_tone():
    t = np.arange(4000) * DT
    rng = np.random.default_rng(2)
    tones = np.vstack([np.cos(0.628 * t), np.sin(0.628 * t), np.cos(1.3 * t), np.sin(1.3 * t)])
    mix = rng.standard_normal((6, 4))
    mix[0] = [1.0, 0.2, 0.1, 0.0]  # channel 0 is dominated by the 0.628 rad/s tone
    x = mix @ tones
    fc = frequency_check(x, DT, channel=0)
    assert abs(fc.omega_dmd / 0.628 - 1) < 1e-4
    assert fc.rel_err_fft < 3e-3 and fc.rel_err_welch < 1e-2
    assert abs(fft_peak(np.sin(1.3 * t), DT) / 1.3 - 1) < 2e-3
    assert abs(welch_peak(np.sin(1.3 * t), DT, 1000) / 1.3 - 1) < 1e-2


def test_dlc1_heave_dmd_frequency_matches_fft():
    from workbench.data import load_sample, state_matrix
    from workbench.data.schema import STATES

    ds = load_sample("S1", span="record").sel(time=slice(1600, 1700))
    x = state_matrix(ds, "truth").T
    x = (x - x.mean(1, keepdims=True)) / x.std(1, keepdims=True)
    fc = frequency_check(x, DT, STATES.index("PtfmHeave"))
    assert abs(fc.omega_dmd / 0.628 - 1) < 3e-3 and fc.rel_err_fft < 3e-3  # paper claim C2


def test_hankel_embedding_shows_spurious_modes():
    x, s_true = damped_record(n_ch=3)  # 3 channels cannot hold 3 modes: embedding is needed
    ref = np.exp(np.r_[s_true, s_true.conj()] * DT)
    res = fit_hankel_dmd(x, DT, d=4, rank=12, reference_eigs=ref)
    assert res.rank == 12 and res.modes.shape == (12, 12)
    genuine = res.table.s[~res.spurious]
    assert genuine.size == 3 and res.spurious.sum() == len(res.table) - 3 >= 3  # the rest: spurious
    for s in s_true:  # every true mode is among the genuine ones
        assert np.min(np.abs(genuine - s)) < 1e-6 * abs(s)


@pytest.mark.parametrize(
    "rank,msg",
    [
        (0, "at least 1"),
        (9, "larger than"),
        (-1, "at least 1"),
        (1.5, "energy fraction"),
        (True, "energy fraction"),
    ],
)
def test_bad_rank(rank, msg):
    x, _ = damped_record()
    with pytest.raises(ConfigError, match=msg):
        fit_dmd(x, DT, rank=rank)


def test_bad_data():
    x, _ = damped_record()
    x[2, 10] = np.nan
    with pytest.raises(DataError, match="non-finite"):
        fit_dmd(x, DT)
    with pytest.raises(DataError, match="2-D"):
        fit_dmd(np.ones(10), DT)
    with pytest.raises(ConfigError, match="dt must be a positive"):
        fit_dmd(damped_record()[0], 0.0)
    with pytest.raises(ConfigError, match="delay depth"):
        fit_hankel_dmd(damped_record()[0], DT, d=0)


def test_a_samples_first_record_is_refused_with_its_transpose_named():
    from workbench.data import load_sample, state_matrix
    from workbench.errors import DataError

    x = state_matrix(load_sample("S5"), "truth")  # (N, 16), samples first
    with pytest.raises(DataError, match=r"pass its transpose \(X.T\)"):
        fit_dmd(x, dt=0.025, rank=6)
    assert fit_dmd(x.T, dt=0.025, rank=6).rank == 6

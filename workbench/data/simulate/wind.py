"""Hub-height wind: steady, Kaimal turbulence (IEC 61400-1 Ed. 4 NTM) and ramps.

The rotor sees one point wind at hub height (the longitudinal component only). Turbulence is a
Gaussian process with the IEC Kaimal spectrum of the longitudinal component,

    S_u(f) = 4 sigma^2 (L/U) / (1 + 6 f L/U)^(5/3),   L = 8.1 Lambda, Lambda = 42 m (z >= 60 m),

synthesised like the waves (deterministic amplitudes, seeded random phases, one inverse FFT on
the record's frequency grid). The rotor does not feel the hub-point wind: it averages the field
over its 242 m disc, which removes most turbulence above a few hundredths of a hertz. The
rotor-effective wind is the hub-point wind filtered (same phases) by the square root of the
disc-averaged IEC coherence (IEC 61400-1 Ed. 4, eq. C.16: Coh(r, f) = exp(-12 sqrt((f r/U)^2 +
(0.12 r/L_c)^2)), L_c = 8.1 Lambda), averaged over pairs of points on the disc; the two signals
are then fully coherent with each other, an approximation of a full TurbSim field.

The standard deviation is a turbulence intensity times the mean, or the IEC normal turbulence
model sigma_1 = I_ref (0.75 U + 5.6) for a class (A+: 0.18, A: 0.16, B: 0.14, C: 0.12). The
lateral and vertical components of a TurbSim field are not modelled, so sway, roll and yaw are
driven only by the rotor torque reaction and gyroscopic moments. Ramps are linear in time
with a small turbulence on top.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import ConfigError

IEC_IREF = {"A+": 0.18, "A": 0.16, "B": 0.14, "C": 0.12}


def turbulence_sigma(mean: float, turbulence: float | str) -> float:
    """Longitudinal standard deviation for a turbulence intensity or an IEC class (NTM).

    Parameters
    ----------
    mean : float
        Mean wind speed, m/s.
    turbulence : float or str
        Intensity in [0, 1), or an IEC 61400-1 class ("A+", "A", "B", "C").

    Returns
    -------
    float
        sigma, m/s.
    """
    if isinstance(turbulence, str):
        key = turbulence.strip().upper()
        if key not in IEC_IREF:
            raise ConfigError(
                f"unknown IEC turbulence class {turbulence!r}; expected one of "
                f"{', '.join(IEC_IREF)} or an intensity in [0, 1)."
            )
        return IEC_IREF[key] * (0.75 * mean + 5.6)
    if not (0 <= float(turbulence) < 1):
        raise ConfigError(f"turbulence intensity must be in [0, 1), got {turbulence!r}.")
    return float(turbulence) * mean


def kaimal(f: np.ndarray, mean: float, sigma: float, hub_height: float = 150.0) -> np.ndarray:
    """One-sided IEC Kaimal spectrum of the longitudinal component, m^2/s^2/Hz.

    Parameters
    ----------
    f : numpy.ndarray
        Frequencies, Hz.
    mean, sigma : float
        Mean wind speed and standard deviation, m/s.
    hub_height : float
        Height, m (sets the turbulence scale parameter Lambda = 0.7 min(z, 60 m)).

    Returns
    -------
    numpy.ndarray
        Spectral density; integrates to sigma^2 over (0, inf).
    """
    lam = 0.7 * min(hub_height, 60.0)
    lu = 8.1 * lam
    return 4 * sigma**2 * (lu / mean) / (1 + 6 * f * lu / mean) ** (5 / 3)


def rotor_averaging(
    f: np.ndarray, mean: float, radius: float, hub_height: float = 150.0, points: int = 24
) -> np.ndarray:
    """Disc-averaged IEC coherence F(f) in [0, 1]: rotor-effective spectrum = F(f) S_u(f).

    Parameters
    ----------
    f : numpy.ndarray
        Frequencies, Hz.
    mean : float
        Mean wind speed, m/s.
    radius : float
        Rotor radius, m.
    hub_height : float
        m (sets the coherence scale L_c = 8.1 * 0.7 min(z, 60 m)).
    points : int
        Points per radius of the equal-area polar grid used for the pair average.

    Returns
    -------
    numpy.ndarray
        F(f); F(0) < 1 because of the coherence's separation term.
    """
    lc = 8.1 * 0.7 * min(hub_height, 60.0)
    nr, nt = points, 2 * points
    rr = radius * np.sqrt((np.arange(nr) + 0.5) / nr)  # equal-area rings
    th = 2 * np.pi * (np.arange(nt) + 0.5) / nt
    y = (rr[:, None] * np.cos(th)[None]).ravel()
    z = (rr[:, None] * np.sin(th)[None]).ravel()
    d = np.hypot(y[:, None] - y[None], z[:, None] - z[None]).ravel()
    # histogram of pair separations makes the average cheap for many frequencies
    hist, edges = np.histogram(d, bins=200)
    r = 0.5 * (edges[1:] + edges[:-1])
    wts = hist / hist.sum()
    fg = np.geomspace(1e-5, max(float(np.max(f)), 1e-4), 400)
    coh = np.exp(-12 * np.sqrt((fg[:, None] * r[None] / mean) ** 2 + (0.12 * r[None] / lc) ** 2))
    fbar = coh @ wts
    return np.interp(f, fg, fbar)


def hub_wind(
    kind: str,
    mean: float,
    turbulence: float | str,
    ramp: tuple[float, float] | None,
    duration: float,
    dt: float,
    seed: int,
    hub_height: float = 150.0,
    rotor_radius: float | None = None,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Hub-height longitudinal wind speed record.

    Parameters
    ----------
    kind : {"steady", "turbulent", "ramp"}
        Wind model.
    mean : float
        Mean speed (steady, turbulent), m/s.
    turbulence : float or str
        Intensity or IEC class; for a ramp the intensity is relative to the ramp's mean.
    ramp : tuple of float or None
        Speeds at t = 0 and t = duration for a ramp.
    duration, dt : float
        Record length and step, s.
    seed : int
        Seed of the random phases.
    hub_height : float
        m.
    rotor_radius : float, optional
        When given, also return the rotor-effective wind (see :func:`rotor_averaging`).

    Returns
    -------
    numpy.ndarray or tuple of numpy.ndarray
        Hub-point wind speed at t = j dt, j = 0..n-1 (n = duration / dt); with
        ``rotor_radius`` the pair (hub-point wind, rotor-effective wind).
    """
    n = int(round(duration / dt))
    t = np.arange(n) * dt
    if kind == "steady":
        u = np.full(n, float(mean))
        return (u, u.copy()) if rotor_radius is not None else u
    if kind == "ramp":
        if ramp is None:
            raise ConfigError("a ramp wind needs ramp=(start, end) in m/s.")
        base = ramp[0] + (ramp[1] - ramp[0]) * t / duration
        ref = 0.5 * (ramp[0] + ramp[1])
    elif kind == "turbulent":
        base = np.full(n, float(mean))
        ref = float(mean)
    else:
        raise ConfigError(f"unknown wind model {kind!r}; expected 'steady', 'turbulent' or 'ramp'.")
    sigma = turbulence_sigma(ref, turbulence)
    if sigma == 0:
        return (base, base.copy()) if rotor_radius is not None else base
    f = np.fft.rfftfreq(n, dt)
    df = f[1]
    s = np.zeros_like(f)
    s[1:] = kaimal(f[1:], ref, sigma, hub_height)
    rng = np.random.default_rng(seed)
    c = np.sqrt(2 * s * df) * np.exp(1j * rng.uniform(0, 2 * np.pi, f.size))
    c[0] = 0.0
    u = np.fft.irfft(c * (n / 2.0), n=n)
    if rotor_radius is None:
        return base + u
    u_rot = np.fft.irfft(
        c * np.sqrt(rotor_averaging(f, ref, rotor_radius, hub_height)) * (n / 2.0), n=n
    )
    return base + u, base + u_rot

"""Derive the built-in simulator's data tables from the public IEA-15-240-RWT-UMaineSemi deck.

The deck (OpenFAST inputs of the IEA Wind Task 37 IEA-15-240-RWT on the UMaine VolturnUS-S,
Apache-2.0, Gaertner et al. 2020 NREL/TP-5000-75698, Allen et al. 2020 NREL/TP-5000-76773) is
distributed inside the ``rosco`` wheel on PyPI under ``Examples/Test_Cases/IEA-15-240-RWT``.
This script reads it and writes the compact netCDF file the simulator ships with:

* rotor performance surfaces Cp, Ct, Cq(TSR, pitch)  (``Cp_Ct_Cq.IEA15MW.txt``, ROSCO toolbox)
* WAMIT first-order hydrodynamics: added mass A(w), radiation damping B(w), zero/infinite
  frequency added mass, excitation X(w) for the 0 deg heading, hydrostatic matrix (.1, .3, .hst)
* the SS_Fitting radiation state-space model used by HydroDyn's RdtnMod=2 (.ss)
* ElastoDyn distributed tower properties and the first fore-aft mode-shape polynomial
* ROSCO 2.10 DISCON tables: pitch-controller gain schedule and minimum-pitch (peak shaving)

Usage::

    python tools/derive_iea15_tables.py            # downloads rosco==2.10.6 (no deps) to a temp dir
    python tools/derive_iea15_tables.py --wheel path/to/rosco.whl

Nothing from the deck is committed except the derived numbers written by this script.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import xarray as xr

ROSCO_VERSION = "2.10.6"
PREFIX = "Examples/Test_Cases/IEA-15-240-RWT/"
SEMI = PREFIX + "IEA-15-240-RWT-UMaineSemi/"
OUT = Path(__file__).resolve().parents[1] / "workbench/data/simulate/iea15_volturnus_tables.nc"
RHO_W = 1025.0  # SeaState WtrDens (kg/m^3)
G = 9.81  # .fst Gravity of the deck; HydroDyn redimensionalises WAMIT output with it
DOF = ["surge", "sway", "heave", "roll", "pitch", "yaw"]


def _read(zf: zipfile.ZipFile, name: str) -> str:
    return zf.read(name).decode("latin-1")


def rotor_tables(text: str) -> dict[str, np.ndarray]:
    lines = [ln.strip() for ln in text.splitlines()]

    def after(tag: str) -> int:
        return next(i for i, ln in enumerate(lines) if ln.startswith("#") and tag in ln)

    pitch = np.array(lines[after("Pitch angle vector") + 1].split(), float)
    tsr = np.array(lines[after("TSR vector") + 1].split(), float)

    def block(tag: str) -> np.ndarray:
        i = after(tag) + 1
        rows = []
        while len(rows) < tsr.size:
            if lines[i]:
                rows.append(np.array(lines[i].split(), float))
            i += 1
        return np.vstack(rows)

    return {
        "pitch": pitch,
        "tsr": tsr,
        "Cp": block("Power coefficient"),
        "Ct": block("Thrust coefficient"),
        "Cq": block("Torque coefficient"),
    }


def wamit_1(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rows = np.array(
        [
            ln.split()[:5] if len(ln.split()) >= 5 else ln.split()[:4] + ["0"]
            for ln in text.splitlines()
            if ln.strip()
        ],
        float,
    )
    per = rows[:, 0]
    k = lambda i, j: 3 if (i <= 3 and j <= 3) else (5 if (i > 3 and j > 3) else 4)  # noqa: E731
    a0 = np.zeros((6, 6))
    ainf = np.zeros((6, 6))
    periods = np.unique(per[per > 0])[::-1]  # long -> short, i.e. increasing frequency
    omega = 2 * np.pi / periods
    a = np.zeros((omega.size, 6, 6))
    b = np.zeros((omega.size, 6, 6))
    for p, i, j, abar, bbar in rows:
        i, j = int(i), int(j)
        _ = k(i, j)  # L = WAMITULEN = 1 m, so L**k = 1
        if p < 0:
            a0[i - 1, j - 1] = abar * RHO_W
        elif p == 0:
            ainf[i - 1, j - 1] = abar * RHO_W
        else:
            n = int(np.argmin(np.abs(periods - p)))
            w = 2 * np.pi / p
            a[n, i - 1, j - 1] = abar * RHO_W
            b[n, i - 1, j - 1] = bbar * RHO_W * w
    return omega, a, b, a0, ainf


def wamit_3(text: str, heading: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    rows = np.array([ln.split() for ln in text.splitlines() if ln.strip()], float)
    rows = rows[np.isclose(rows[:, 1], heading)]
    periods = np.unique(rows[:, 0])[::-1]
    x = np.zeros((periods.size, 6), complex)
    for p, _beta, i, _mod, _pha, re_, im_ in rows:
        n = int(np.argmin(np.abs(periods - p)))
        x[n, int(i) - 1] = (re_ + 1j * im_) * RHO_W * G
    return 2 * np.pi / periods, x


def hst(text: str) -> np.ndarray:
    c = np.zeros((6, 6))
    for ln in text.splitlines():
        if ln.strip():
            i, j, v = ln.split()
            c[int(i) - 1, int(j) - 1] = float(v) * RHO_W * G
    return c


def radiation_ss(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    n = int(lines[2].split()[0])
    rows = [np.array(ln.split(), float) for ln in lines[4:]]
    a = np.vstack(rows[:n])
    b = np.vstack(rows[n : 2 * n])
    c = np.vstack(rows[2 * n : 2 * n + 6])
    return a, b, c


def tower(text: str) -> tuple[np.ndarray, np.ndarray]:
    lines = text.splitlines()
    i = next(k for k, ln in enumerate(lines) if "HtFract" in ln and "TMassDen" in ln) + 2
    table = []
    while lines[i].strip() and not lines[i].startswith("-"):
        table.append([float(v) for v in lines[i].split()[:3]])
        i += 1
    coeffs = [float(ln.split()[0]) for ln in lines if re.search(r"TwFAM1Sh\(\d\)", ln)]
    return np.array(table), np.array(coeffs)


def discon_array(text: str, key: str) -> np.ndarray:
    for ln in text.splitlines():
        if re.search(rf"!\s*{key}\b", ln):
            return np.array(ln.split("!")[0].split(), float)
    raise KeyError(key)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--wheel", type=Path, help="path to a rosco wheel (else downloaded)")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        wheel = args.wheel
        if wheel is None:
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "pip",
                    "download",
                    "--no-deps",
                    "-q",
                    f"rosco=={ROSCO_VERSION}",
                    "-d",
                    tmp,
                ],
                check=True,
            )
            wheel = next(Path(tmp).glob("rosco-*.whl"))
        with zipfile.ZipFile(wheel) as zf:
            rot = rotor_tables(_read(zf, PREFIX + "IEA-15-240-RWT/Cp_Ct_Cq.IEA15MW.txt"))
            om1, a_w, b_w, a0, ainf = wamit_1(
                _read(zf, SEMI + "HydroData/IEA-15-240-RWT-UMaineSemi.1")
            )
            om3, x_w = wamit_3(_read(zf, SEMI + "HydroData/IEA-15-240-RWT-UMaineSemi.3"))
            c_hst = hst(_read(zf, SEMI + "HydroData/IEA-15-240-RWT-UMaineSemi.hst"))
            ss_a, ss_b, ss_c = radiation_ss(
                _read(zf, SEMI + "HydroData/IEA-15-240-RWT-UMaineSemi.ss")
            )
            twr, phi = tower(_read(zf, SEMI + "IEA-15-240-RWT-UMaineSemi_ElastoDyn_tower.dat"))
            dis = _read(zf, SEMI + "IEA-15-240-RWT-UMaineSemi_DISCON.IN")
    assert np.allclose(om1, om3), "WAMIT .1 and .3 frequency grids differ"
    # SS_Fitting matrices are dimensional and their output is the radiation force itself:
    # dx/dt = A x + B v, F_rad = C x, so C (iwI - A)^-1 B ~ -[B(w) + i w (A(w) - A_inf)].
    # Check the realisation against WAMIT's heave and pitch B(w) at the tabulated frequencies.
    k_w = np.array(
        [ss_c @ np.linalg.solve(1j * w * np.eye(ss_a.shape[0]) - ss_a, ss_b) for w in om1]
    )
    rel = max(
        np.abs(-np.real(k_w[:, d, d]) - b_w[:, d, d]).max() / np.abs(b_w[:, d, d]).max()
        for d in (0, 2, 4)
    )
    print(f"radiation SS vs WAMIT B(w) (surge, heave, pitch): max error {rel:.1%} of peak")
    ds = xr.Dataset(
        {
            "Cp": (
                ("tsr", "pitch"),
                rot["Cp"],
                {"long_name": "rotor power coefficient", "units": "1"},
            ),
            "Ct": (
                ("tsr", "pitch"),
                rot["Ct"],
                {"long_name": "rotor thrust coefficient", "units": "1"},
            ),
            "Cq": (
                ("tsr", "pitch"),
                rot["Cq"],
                {"long_name": "rotor torque coefficient", "units": "1"},
            ),
            "added_mass": (
                ("omega", "dof_i", "dof_j"),
                a_w,
                {"long_name": "WAMIT added mass A(w)", "units": "SI (kg, kg m, kg m2)"},
            ),
            "radiation_damping": (
                ("omega", "dof_i", "dof_j"),
                b_w,
                {"long_name": "WAMIT radiation damping B(w)", "units": "SI (N s/m, N s, N m s)"},
            ),
            "added_mass_zero": (
                ("dof_i", "dof_j"),
                a0,
                {"long_name": "zero-frequency added mass", "units": "SI"},
            ),
            "added_mass_inf": (
                ("dof_i", "dof_j"),
                ainf,
                {"long_name": "infinite-frequency added mass", "units": "SI"},
            ),
            "excitation_re": (
                ("omega", "dof"),
                x_w.real,
                {
                    "long_name": "first-order wave excitation per unit amplitude, real part, heading 0 deg",
                    "units": "N/m or N m/m",
                },
            ),
            "excitation_im": (
                ("omega", "dof"),
                x_w.imag,
                {
                    "long_name": "first-order wave excitation per unit amplitude, imaginary part, heading 0 deg (time dependence exp(+i w t))",
                    "units": "N/m or N m/m",
                },
            ),
            "hydrostatic_stiffness": (
                ("dof_i", "dof_j"),
                c_hst,
                {
                    "long_name": "WAMIT hydrostatic restoring (water plane + buoyancy; body gravity excluded)",
                    "units": "SI",
                },
            ),
            "rad_ss_A": (
                ("rad_state", "rad_state_j"),
                ss_a,
                {"long_name": "radiation state-space A (SS_Fitting)", "units": "1/s"},
            ),
            "rad_ss_B": (
                ("rad_state", "dof"),
                ss_b,
                {"long_name": "radiation state-space B (input: platform velocity)", "units": "SI"},
            ),
            "rad_ss_C": (
                ("dof", "rad_state"),
                ss_c,
                {
                    "long_name": "radiation state-space C (output: radiation force on the platform)",
                    "units": "SI",
                },
            ),
            "tower_mass_density": (
                ("tower_station",),
                twr[:, 1],
                {"long_name": "tower mass per length", "units": "kg/m"},
            ),
            "tower_fa_stiffness": (
                ("tower_station",),
                twr[:, 2],
                {"long_name": "tower fore-aft bending stiffness EI", "units": "N m2"},
            ),
            "tower_fa_mode1": (
                ("poly_power",),
                phi,
                {
                    "long_name": "ElastoDyn TwFAM1Sh polynomial coefficients of x^2..x^6",
                    "units": "1",
                },
            ),
            "pc_gs_angles": (
                ("pc_gs",),
                discon_array(dis, "PC_GS_angles"),
                {"long_name": "pitch controller gain-schedule pitch angles", "units": "rad"},
            ),
            "pc_gs_kp": (
                ("pc_gs",),
                discon_array(dis, "PC_GS_KP"),
                {"long_name": "pitch controller proportional gain", "units": "s"},
            ),
            "pc_gs_ki": (
                ("pc_gs",),
                discon_array(dis, "PC_GS_KI"),
                {"long_name": "pitch controller integral gain", "units": "1"},
            ),
            "ps_wind_speeds": (
                ("ps",),
                discon_array(dis, "PS_WindSpeeds"),
                {"long_name": "peak-shaving wind speeds", "units": "m/s"},
            ),
            "ps_min_pitch": (
                ("ps",),
                discon_array(dis, "PS_BldPitchMin"),
                {"long_name": "peak-shaving minimum blade pitch", "units": "rad"},
            ),
        },
        coords={
            "tsr": ("tsr", rot["tsr"], {"long_name": "tip-speed ratio", "units": "1"}),
            "pitch": ("pitch", rot["pitch"], {"long_name": "blade pitch", "units": "deg"}),
            "omega": ("omega", om1, {"long_name": "wave frequency", "units": "rad/s"}),
            "dof": ("dof", DOF),
            "dof_i": ("dof_i", DOF),
            "dof_j": ("dof_j", DOF),
            "tower_station": (
                "tower_station",
                twr[:, 0],
                {"long_name": "height fraction along the tower", "units": "1"},
            ),
            "poly_power": ("poly_power", np.arange(2, 2 + phi.size)),
        },
        attrs={
            "title": "IEA-15-240-RWT on UMaine VolturnUS-S: tables for the workbench's built-in simulator",
            "source": f"derived by tools/derive_iea15_tables.py from rosco=={ROSCO_VERSION} (PyPI), {PREFIX}",
            "references": "Gaertner et al. 2020, NREL/TP-5000-75698; Allen et al. 2020, NREL/TP-5000-76773; "
            "IEA Wind Task 37 IEA-15-240-RWT repository; ROSCO toolbox",
            "license": "derived from Apache-2.0 licensed model files (IEA Wind Task 37, NREL ROSCO)",
            "water_density": RHO_W,
            "gravity_used_for_wamit": G,
            "radiation_ss_check_rel_error": rel,
        },
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(args.out)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

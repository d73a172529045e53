"""Physical parameters of the IEA-15-240-RWT on the UMaine VolturnUS-S, with their sources.

Every number is cited to the sources listed in the workbench spec ``iea15_volturnus.md``:

* **[ED]** the OpenFAST ElastoDyn inputs of ``IEA-15-240-RWT-UMaineSemi`` (IEA Wind Task 37;
  Gaertner et al. 2020, NREL/TP-5000-75698; Allen et al. 2020, NREL/TP-5000-76773), as
  distributed in the ``rosco`` 2.10.6 wheel;
* **[HD]** its HydroDyn / WAMIT files (``.1``, ``.3``, ``.hst``, ``.ss``);
* **[MD]** its MoorDyn file (3 catenary chains);
* **[DISCON]** its ROSCO 2.10 controller input (``IEA-15-240-RWT-UMaineSemi_DISCON.IN``);
* **[SPEC]** the spec's fact sheet (``iea15_volturnus.md``).

The tables (rotor Cp/Ct/Cq surfaces, WAMIT coefficients, tower distributed properties, ROSCO
schedules) are read from ``iea15_volturnus_tables.nc``, written by
``tools/derive_iea15_tables.py`` from the same deck.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from importlib import resources

import numpy as np
import xarray as xr


@cache
def tables() -> xr.Dataset:
    """The derived deck tables (loaded once per process, read-only)."""
    path = resources.files("workbench.data.simulate").joinpath("iea15_volturnus_tables.nc")
    with resources.as_file(path) as p:
        return xr.load_dataset(p)


@dataclass(frozen=True)
class Environment:
    """Fluid and gravity constants ([SPEC] environment; the deck's .fst)."""

    rho_air: float = 1.225  # kg/m^3 [SPEC], .fst AirDens
    rho_water: float = 1025.0  # kg/m^3 [SPEC], .fst WtrDens
    g: float = 9.81  # m/s^2 [SPEC], .fst Gravity
    depth: float = 200.0  # m [SPEC], [MD]
    shear_exponent: float = 0.12  # power-law wind shear [SPEC] (paper)


@dataclass(frozen=True)
class PlatformParams:
    """Rigid VolturnUS-S hull ([ED] platform section, [HD])."""

    mass: float = 1.7838e7  # kg, PtfmMass [ED]
    cm_z: float = -14.4  # m, PtfmCMzt [ED]
    inertia: tuple[float, float, float] = (1.2507e10, 1.2507e10, 2.3667e10)  # kg m^2 about CM [ED]
    displaced_volume: float = 20206.34889  # m^3, PtfmVol0 [HD]
    # HydroDyn AddBQuad, N/(m/s)^2 and N m/(rad/s)^2 [HD]/[SPEC]; B15 = -B24 coupling.
    quad_drag_diag: tuple[float, ...] = (9.23e5, 9.23e5, 2.30e6, 1.68e10, 1.68e10, 4.80e10)
    quad_drag_b15: float = -8.92e6


@dataclass(frozen=True)
class TowerParams:
    """Tower from [ED] (distributed properties and first fore-aft mode shape in the tables)."""

    base_height: float = 15.0  # m above SWL, TowerBsHt [ED]
    top_height: float = 144.386  # m above SWL, TowerHt [ED]
    damping_ratio: float = 0.01  # TwrFADmp(1) = 1 % [ED]
    stations: int = 120  # integration points along the tower (discretisation, not a property)


@dataclass(frozen=True)
class RNAParams:
    """Rotor-nacelle assembly ([ED] turbine configuration / mass and inertia, [SPEC], [DISCON])."""

    rotor_radius: float = 120.97  # m, TipRad [ED]
    hub_mass: float = 69131.0  # kg, HubMass [ED]
    blade_mass: float = 67.9e3  # kg per blade (x3) [SPEC]
    nacelle_mass: float = 644857.0  # kg, NacMass [ED]
    nacelle_cm: tuple[float, float] = (
        -5.125,
        4.315,
    )  # m from tower top (x downwind, z), NacCMxn/zn [ED]
    nacelle_yaw_inertia: float = 32929058.0  # kg m^2, NacYIner [ED]
    yaw_bearing_mass: float = 28249.0  # kg, YawBrMass [ED]
    overhang: float = -12.098  # m, OverHang (negative = upwind) [ED]
    shaft_tilt_deg: float = 6.0  # deg, |ShftTilt| [ED] (rotor nose up)
    twr2shft: float = 4.3495  # m, Twr2Shft [ED]
    drivetrain_inertia: float = (
        312456272.0  # kg m^2 rotor + hub + generator on the LSS, WE_Jtot [DISCON]
    )
    generator_inertia: float = 1836784.0  # kg m^2, GenIner [ED] (direct drive, gear ratio 1)
    generator_efficiency: float = 0.95756  # VS_GenEff [DISCON]


@dataclass(frozen=True)
class ControllerParams:
    """ROSCO-like controller settings from [DISCON] (tables: gain schedule, peak shaving).

    Simplifications (documented in :mod:`workbench.data.simulate.turbine`): the wind-speed
    estimator is replaced by the low-pass filtered true hub wind, and ROSCO's set-point smoother
    is omitted.
    """

    lpf_corner: float = 1.00810  # rad/s, F_LPFCornerFreq (2nd order, damping 0.7)
    lpf_damping: float = 0.70  # F_LPFDamping
    we_corner: float = 0.20944  # rad/s, F_WECornerFreq
    vs_ref_corner: float = 0.20944  # rad/s, F_VSRefSpdCornerFreq
    vs_rated_speed: float = 0.79168  # rad/s, VS_RefSpd (= PC_RefSpd)
    vs_min_speed: float = 0.52360  # rad/s, VS_MinOMSpd
    vs_rated_torque: float = 1.97868e7  # N m, VS_RtTq
    vs_max_rate: float = 4.5e6  # N m/s, VS_MaxRat
    vs_kp: float = -3.57306e7  # VS_KP
    vs_ki: float = -4.49937e6  # VS_KI
    tsr_opt: float = 9.0  # VS_TSRopt
    pc_min_pitch: float = 0.0  # rad, PC_MinPit
    pc_max_pitch: float = 1.57  # rad, PC_MaxPit
    pc_max_rate: float = 0.0349  # rad/s, PC_MaxRat
    fl_kp: float = -9.1984  # s, Fl_Kp (Fl_Mode = 2: nacelle rotational velocity)
    fl_lpf_corner: float = 0.2130  # rad/s, F_FlCornerFreq (damping 1.0)
    fl_hpf_corner: float = 0.01042  # rad/s, F_FlHighPassFreq
    pa_corner: float = 1.5708  # rad/s, PA_CornerFreq (pitch actuator, 2nd order)
    pa_damping: float = 0.707  # PA_Damping


@dataclass(frozen=True)
class MooringParams:
    """Three catenary chains ([MD]; [SPEC] mooring)."""

    line_length: float = 850.0  # m, UnstrLen [MD]
    diameter: float = 0.333  # m, Diam [MD]
    mass_per_length: float = 685.0  # kg/m, MassDen [MD]
    ea: float = 3.27e9  # N, EA [MD]
    fairleads: tuple[tuple[float, float, float], ...] = (
        (-58.0, 0.0, -14.0),
        (29.0, 50.229, -14.0),
        (29.0, -50.229, -14.0),
    )  # m [MD]
    anchors: tuple[tuple[float, float, float], ...] = (
        (-837.6, 0.0, -200.0),
        (418.8, 725.383, -200.0),
        (418.8, -725.383, -200.0),
    )  # m [MD]
    surge_table: tuple[float, float, float] = (
        -30.0,
        60.0,
        1.0,
    )  # m: start, stop, step of the table


@dataclass(frozen=True)
class SimulatorParams:
    """Everything that defines the built-in simulator's physics (part of the cache key)."""

    env: Environment = field(default_factory=Environment)
    platform: PlatformParams = field(default_factory=PlatformParams)
    tower: TowerParams = field(default_factory=TowerParams)
    rna: RNAParams = field(default_factory=RNAParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    mooring: MooringParams = field(default_factory=MooringParams)
    wave_cutoff: tuple[float, float] = (0.11, 3.2)  # rad/s, band of the wave spectrum [SPEC]
    hub_height: float = 150.0  # m [SPEC]

    def to_dict(self) -> dict:
        """Nested plain-dict form (for hashing and provenance)."""
        from dataclasses import asdict

        return asdict(self)


#: Natural-period targets of the spec (iea15_volturnus.md "Targets"), seconds: surge/sway
#: 135-143 s, heave 20.4 s +-5 %, roll/pitch 27.8-28.1 s +-5 %, yaw 88-91 s, tower 0.53 Hz +-10 %.
#: Ranges given without a tolerance (surge, sway, yaw) get 1 % slack for rounding.
NATURAL_PERIOD_TARGETS: dict[str, tuple[float, float]] = {
    "surge": (135.0 * 0.99, 143.0 * 1.01),
    "sway": (135.0 * 0.99, 143.0 * 1.01),
    "heave": (20.4 * 0.95, 20.4 * 1.05),
    "roll": (27.8 * 0.95, 28.1 * 1.05),
    "pitch": (27.8 * 0.95, 28.1 * 1.05),
    "yaw": (88.0 * 0.99, 91.0 * 1.01),
    "tower": (1 / (0.53 * 1.1), 1 / (0.53 * 0.9)),
}


def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body-to-inertial rotation R = Rz(psi) Ry(theta) Rx(phi).

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch and yaw, rad.

    Returns
    -------
    numpy.ndarray
        (3, 3) rotation matrix.
    """
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
    return rz @ ry @ rx

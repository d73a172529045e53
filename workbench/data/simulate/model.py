"""The built-in FOWT simulator: an approximation of OpenFAST for the IEA-15MW on VolturnUS-S.

**This is not OpenFAST.** It is a reduced-physics model of the same machine, built from the
same public input deck (see :mod:`workbench.data.simulate.params`), meant to give the
estimation workbench realistic, reproducible data on any machine. What it has:

* 6-DOF rigid platform + first tower fore-aft mode (:mod:`~.structure`), mass and inertia of
  ElastoDyn, gravity from the exact potential (overhang, tower gravity softening);
* hydrostatics of WAMIT (.hst) with the buoyancy preload of PtfmVol0; infinite-frequency added
  mass plus HydroDyn's state-space radiation memory (.ss, 60 states; its fit is slightly
  non-passive below ~0.25 rad/s, i.e. negative damping in surge/sway/roll/pitch, so the smallest
  constant linear damping per DOF that makes Re of the fitted damping non-negative at every
  frequency is added — :attr:`FOWTModel.passivity_damping`, at most 2 % of the WAMIT peak
  damping); first-order WAMIT
  excitation (:mod:`~.waves`); HydroDyn's quadratic drag (AddBQuad) on the velocity relative to
  a uniform current (current drag);
* quasi-static MoorPy catenary mooring, tabulated in surge (:mod:`~.mooring`);
* quasi-steady rotor thrust/torque from the Cp/Ct surfaces at the relative hub wind
  (aerodynamic damping), gyroscopic and generator-reaction moments, rigid drivetrain, and a
  ROSCO-like torque / pitch controller (:mod:`~.turbine`).

What it lacks (so statistics differ from OpenFAST's; the README and ``python -m workbench.data
stats`` say by how much): second-order wave forces (mean and slow drift), mooring-line
dynamics, blade and second tower modes, tower side-side motion, a full-field turbulent wind
(only the hub-height longitudinal component drives the rotor), dynamic inflow.

Time integration: the linear part (structure, hydrostatics, linear mooring at rest, radiation
states, tower damping) is propagated exactly, x_{n+1} = e^{Lh} x_n + ..., and the remaining
loads (nonlinear mooring, quadratic drag, aerodynamics, controller, gyroscopics) enter as a
forcing with second-order exponential time differencing (ETD2, Cox & Matthews 2002); the wave
excitation enters with an exact first-order hold. The controller runs at the 40 Hz step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from workbench.data.cases import LoadCase
from workbench.data.simulate.mooring import mooring_table
from workbench.data.simulate.params import SimulatorParams, tables
from workbench.data.simulate.structure import Structure, build_structure
from workbench.data.simulate.turbine import Controller, RotorAero
from workbench.data.simulate.waves import excitation_transfer, synthesize, wave_components
from workbench.data.simulate.wind import hub_wind
from workbench.errors import ConfigError

DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw", "tower")
NQ = 7


@dataclass(frozen=True)
class SimulationOptions:
    """Switches of a simulation run (all part of the cache key).

    Parameters
    ----------
    aero : bool
        Rotor loads and controller on; False gives a parked, non-rotating rotor with no wind load.
    waves : bool
        Wave excitation on.
    quadratic_drag : bool
        HydroDyn quadratic drag on (off makes the hydrodynamics linear, e.g. for decay tests).
    initial : {"equilibrium", "rest"}
        Start from the static equilibrium at the initial wind (default; like the shared OpenFAST
        runs, which start near equilibrium) or from the undisplaced position.
    initial_offset : tuple of float, optional
        Displacement (7 values: m, rad, m) added to the initial position, for free-decay tests.
    ramp_s : float
        Length of the smooth start: the wave excitation and the wind's deviation from its
        initial value are faded in with a half-cosine over this time (s), so the start does not
        kick the lightly damped sway, roll and yaw modes. The wave elevation and wind records
        carry the same ramp, so inputs and response stay consistent. 0 disables it.
    dt : float
        Time step, s.
    """

    aero: bool = True
    waves: bool = True
    quadratic_drag: bool = True
    initial: str = "equilibrium"
    initial_offset: tuple[float, ...] | None = None
    ramp_s: float = 100.0
    dt: float = 0.025

    def __post_init__(self) -> None:
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ConfigError(f"the simulation time step dt must be positive, got {self.dt!r} s.")
        if not (self.ramp_s >= 0):
            raise ConfigError(f"ramp_s must be non-negative, got {self.ramp_s!r} s.")
        if self.initial not in ("equilibrium", "rest"):
            raise ConfigError(f"initial must be 'equilibrium' or 'rest', got {self.initial!r}.")


class FOWTModel:
    """Assembled simulator for one parameter set (see module docstring).

    Parameters
    ----------
    params : SimulatorParams, optional
        Physical parameters (defaults: the deck's values).
    mooring : dict, optional
        A precomputed :func:`~.mooring.mooring_table` (the data cache stores it).
    """

    def __init__(self, params: SimulatorParams | None = None, mooring: dict | None = None) -> None:
        self.p = params or SimulatorParams()
        self.s: Structure = build_structure(self.p)
        self.moor = mooring if mooring is not None else mooring_table(self.p)
        t = tables()
        env = self.p.env
        self.c_hst = t["hydrostatic_stiffness"].values
        self.a_inf = t["added_mass_inf"].values
        self.ss_a = t["rad_ss_A"].values
        self.ss_b = t["rad_ss_B"].values
        self.ss_c = t["rad_ss_C"].values
        self.nr = self.ss_a.shape[0]
        self.n = 2 * NQ + 1 + self.nr
        i0 = int(np.argmin(np.abs(self.moor["surge"])))
        self.k_moor0 = self.moor["stiffness"][i0]
        # constant loads: gravity (weight, overhang) + buoyancy of the displaced volume
        self.f_const = self.s.gravity_force.copy()
        self.f_const[2] += env.rho_water * env.g * self.p.platform.displaced_volume
        self.m_tot = self.s.mass_matrix.copy()
        self.m_tot[:6, :6] += self.a_inf
        self.k_lin = self.s.gravity_stiffness.copy()
        self.k_lin[:6, :6] += self.c_hst + self.k_moor0
        self.k_lin[6, 6] += self.s.tower_stiffness
        self.passivity_damping = self._passivity_damping()
        self.d_lin = np.zeros((NQ, NQ))
        self.d_lin[:6, :6] = np.diag(self.passivity_damping)
        self.d_lin[6, 6] = self.s.tower_damping
        self.j_drive = self.p.rna.drivetrain_inertia
        self.j_rotor = self.p.rna.drivetrain_inertia  # direct drive: generator spins with the rotor
        self.aero = RotorAero(self.p)
        b = np.zeros((6, 6))
        b[np.diag_indices(6)] = self.p.platform.quad_drag_diag
        b[0, 4] = b[4, 0] = self.p.platform.quad_drag_b15
        b[1, 3] = b[3, 1] = -self.p.platform.quad_drag_b15
        self.b_quad = b
        sdir = self.s.shaft_dir
        skew = np.array(
            [[0.0, -sdir[2], sdir[1]], [sdir[2], 0.0, -sdir[0]], [-sdir[1], sdir[0], 0.0]]
        )
        self._urel_row = sdir @ self.s.apex_jacobian
        self._thrust_gen = self.s.apex_jacobian.T @ sdir
        self._torque_gen = self.s.rna_rot_jacobian.T @ sdir
        self._gyro_gen = self.s.rna_rot_jacobian.T @ skew @ self.s.rna_rot_jacobian
        self.L, self.G = self._linear_system()
        self._etd: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------------ linear part
    def _passivity_damping(self) -> np.ndarray:
        """Smallest constant damping per DOF making the fitted radiation damping non-negative.

        The radiation force of the state-space model is K(iw) v with K(iw) = C (iwI - A)^-1 B;
        its damping is -Re K_jj(w). Returns max(0, max_w Re K_jj(w)) on 0.002-6 rad/s.
        """
        lam, vec = np.linalg.eig(self.ss_a)
        left = self.ss_c @ vec
        right = np.linalg.solve(vec, self.ss_b)
        w = np.geomspace(2e-3, 6.0, 3000)
        out = np.zeros(6)
        for j in range(6):
            k = (left[j][None, :] * right[:, j][None, :] / (1j * w[:, None] - lam[None, :])).sum(1)
            out[j] = max(0.0, float(np.max(k.real)))
        return out

    def _linear_system(self) -> tuple[np.ndarray, np.ndarray]:
        n, nr = self.n, self.nr
        minv = np.linalg.inv(self.m_tot)
        L = np.zeros((n, n))
        L[0:NQ, NQ : 2 * NQ] = np.eye(NQ)
        L[NQ : 2 * NQ, 0:NQ] = -minv @ self.k_lin
        L[NQ : 2 * NQ, NQ : 2 * NQ] = -minv @ self.d_lin
        L[NQ : 2 * NQ, 2 * NQ + 1 :] = minv[:, :6] @ self.ss_c
        L[2 * NQ + 1 :, NQ : NQ + 6] = self.ss_b
        L[2 * NQ + 1 :, 2 * NQ + 1 :] = self.ss_a
        G = np.zeros((n, NQ + 1))
        G[NQ : 2 * NQ, 0:NQ] = minv
        G[2 * NQ, NQ] = 1.0 / self.j_drive
        assert nr == n - 2 * NQ - 1
        return L, G

    def _etd_matrices(self, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if h not in self._etd:
            n, m = self.n, self.G.shape[1]
            big = np.zeros((n + 2 * m, n + 2 * m))
            big[:n, :n] = self.L * h
            big[:n, n : n + m] = self.G * h
            big[n : n + m, n + m :] = np.eye(m)
            e = expm(big)
            self._etd[h] = (e[:n, :n], e[:n, n : n + m], e[:n, n + m :])
        return self._etd[h]

    # ------------------------------------------------------------------ loads
    def mooring_force(self, q: np.ndarray) -> np.ndarray:
        """Mooring load on the platform (6,) at q: surge table + first-order coupling."""
        xs = self.moor["surge"]
        x = min(max(q[0], xs[0]), xs[-1])
        k = min(int((x - xs[0]) / (xs[1] - xs[0])), xs.size - 2)
        f = (x - xs[k]) / (xs[1] - xs[0])
        force = (1 - f) * self.moor["force"][k] + f * self.moor["force"][k + 1]
        stiff = (1 - f) * self.moor["stiffness"][k] + f * self.moor["stiffness"][k + 1]
        return force - stiff[:, 1:6] @ q[1:6]

    def _rotor_loads(
        self, qd: np.ndarray, omega: float, pitch: float, wind: float, torque_gen: float
    ) -> tuple[np.ndarray, float, float, float]:
        """Generalised rotor loads (7,), aero torque, thrust and relative wind.

        Thrust T along the shaft at the apex, J_apex^T (T s); generator reaction on the nacelle
        about the shaft, R^T (Q_gen s); gyroscopic reaction -w x H = J Omega (s x w) with the
        nacelle angular velocity w = R qdot, H = J Omega s (R, J_apex: RNA Jacobians).
        """
        u_rel = wind - float(self._urel_row @ qd)
        thrust, q_aero = self.aero.loads(u_rel, omega, pitch)
        f = thrust * self._thrust_gen + torque_gen * self._torque_gen
        f += (self.j_rotor * omega) * (self._gyro_gen @ qd)
        return f, q_aero, thrust, u_rel

    def residual_loads(
        self, q: np.ndarray, qd: np.ndarray, current: float, quadratic_drag: bool = True
    ) -> np.ndarray:
        """Loads outside the linear part except rotor and waves: preload, mooring rest, drag.

        Parameters
        ----------
        q, qd : numpy.ndarray
            Generalised positions and velocities (7,).
        current : float
            Uniform current speed along x, m/s.
        quadratic_drag : bool
            Include HydroDyn's quadratic drag.

        Returns
        -------
        numpy.ndarray
            Generalised load (7,).
        """
        f = self.f_const.copy()
        f[:6] += self.mooring_force(q) + self.k_moor0 @ q[:6]
        if quadratic_drag:
            v = qd[:6].copy()
            v[0] -= current
            f[:6] -= self.b_quad @ (np.abs(v) * v)
        return f

    # ------------------------------------------------------------------ steady state
    def steady_state(
        self, wind: float, current: float = 0.0, aero: bool = True
    ) -> dict[str, float | np.ndarray]:
        """Static equilibrium at a steady wind: platform position, rotor speed, pitch, torque.

        The rotor operating point is the controller's steady state (TSR tracking below rated,
        rated speed and torque with the pitch that balances the aerodynamic torque above, never
        below the peak-shaving minimum pitch); the platform position solves the nonlinear
        static balance by Newton iteration.

        Parameters
        ----------
        wind : float
            Steady rotor-effective wind speed, m/s.
        current : float
            Current speed, m/s.
        aero : bool
            Rotor loads on (False: parked rotor, no wind load).

        Returns
        -------
        dict
            ``q`` (7,), ``omega`` (rad/s), ``pitch`` (rad), ``torque`` (N m).
        """
        c = self.p.controller
        radius = self.p.rna.rotor_radius
        omega, pitch, torque = 0.0, 0.0, 0.0
        q = np.zeros(NQ)
        if aero:
            t = tables()
            pmin = max(
                c.pc_min_pitch,
                float(np.interp(wind, t["ps_wind_speeds"].values, t["ps_min_pitch"].values)),
            )
            omega = min(max(c.tsr_opt * wind / radius, c.vs_min_speed), c.vs_rated_speed)
            pitch = pmin
            _, q_aero = self.aero.loads(wind, omega, pitch)
            if q_aero > c.vs_rated_torque:  # above rated: pitch to shed torque
                lo, hi = pmin, c.pc_max_pitch
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    if self.aero.loads(wind, omega, mid)[1] > c.vs_rated_torque:
                        lo = mid
                    else:
                        hi = mid
                pitch = 0.5 * (lo + hi)
            torque = min(self.aero.loads(wind, omega, pitch)[1], c.vs_rated_torque)
        qd0 = np.zeros(NQ)
        for _ in range(30):
            f = self.residual_loads(q, qd0, current)
            if aero:
                f += self._rotor_loads(qd0, omega, pitch, wind, torque)[0]
            r = f - self.k_lin @ q
            # Jacobian: -k_lin plus the mooring table's change of stiffness (secant in surge)
            jac = -self.k_lin.copy()
            dq = np.zeros(NQ)
            dq[0] = 1e-3
            jac[:6, 0] += (self.mooring_force(q + dq) - self.mooring_force(q - dq))[
                :6
            ] / 2e-3 + self.k_moor0[:, 0]
            step = np.linalg.solve(jac, -r)
            q = q + step
            if np.abs(step).max() < 1e-9:
                break
        return {"q": q, "omega": omega, "pitch": pitch, "torque": torque}

    # ------------------------------------------------------------------ modes
    def natural_modes(self) -> list[dict[str, float | str]]:
        """Natural periods and damping of the parked linear system (no wind, rotor stopped).

        Each mechanical eigenvalue s of L (structure + hydrostatics + mooring at rest +
        radiation states) is assigned to the DOF with the largest share of its eigenvector's
        displacement part (rotations weighted by 50 m, so 1 deg ~ 0.9 m).

        Returns
        -------
        list of dict
            One per DOF: ``dof``, ``period`` (2 pi / |Im s|, s), ``frequency_hz``,
            ``damping_ratio`` (-Re s / |s|).
        """
        lam, vec = np.linalg.eig(self.L)
        scale = np.array([1, 1, 1, 50, 50, 50, 1.0])
        out = []
        taken: set[int] = set()
        disp = np.abs(vec[:NQ, :]) * scale[:, None]
        mech = disp.sum(axis=0) / (np.abs(vec).sum(axis=0) + 1e-300)
        for j, name in enumerate(DOF_NAMES):
            share = disp[j] / (disp.sum(axis=0) + 1e-300)
            score = np.where((lam.imag > 1e-4) & (mech > 0.02), share, -1.0)
            for k in taken:
                score[k] = -1.0
            k = int(np.argmax(score))
            taken.add(k)
            s = lam[k]
            out.append(
                {
                    "dof": name,
                    "period": float(2 * np.pi / abs(s.imag)),
                    "frequency_hz": float(abs(s.imag) / (2 * np.pi)),
                    "damping_ratio": float(-s.real / abs(s)),
                }
            )
        return out

    # ------------------------------------------------------------------ simulation
    def simulate(
        self, case: LoadCase, options: SimulationOptions | None = None
    ) -> dict[str, np.ndarray]:
        """Simulate one load case.

        Parameters
        ----------
        case : LoadCase
            Environment (waves, wind, current, seeds, duration).
        options : SimulationOptions, optional
            Switches.

        Returns
        -------
        dict of numpy.ndarray
            ``time`` (n,), ``q`` and ``qd`` (n, 7) in m, rad, m/s, rad/s; ``omega`` and
            ``omega_dot`` (rad/s, rad/s^2); ``pitch`` (rad); ``gen_torque`` (N m); ``thrust``
            (N); ``wind`` (hub point), ``wind_rotor`` (rotor-effective) and ``wind_rel`` (rotor-
            effective minus the apex velocity), m/s; ``wave`` (m).
        """
        o = options or SimulationOptions()
        h = o.dt
        n, wave, f_wave, wind, wind_rotor = self._environment(case, o)
        phi, g0, g1 = self._etd_matrices(h)
        ex = _wave_forcing(f_wave, g0, g1)
        x, st, ctrl = self._initial_state(case, o, wind_rotor)
        out_q, out_qd, out = self._integrate(case, o, x, st, ctrl, wind_rotor, ex, (phi, g0, g1))
        return {
            "time": np.arange(n) * h,
            "q": out_q,
            "qd": out_qd,
            **out,
            "wind": wind,
            "wind_rotor": wind_rotor,
            "wave": wave,
        }

    def _environment(self, case: LoadCase, o: SimulationOptions) -> tuple:
        """Steps, wave elevation (n,), excitation (n, 6), hub and rotor wind, faded in."""
        h = o.dt
        n, omega_grid, c = wave_components(
            case.wave if o.waves else "still",
            case.hs,
            case.tp,
            case.jonswap_gamma if case.wave == "jonswap" else 1.0,
            case.duration,
            h,
            case.wave_seed,
            self.p.wave_cutoff,
        )
        wave = synthesize(omega_grid, c, n)
        f_wave = synthesize(omega_grid, c, n, excitation_transfer(omega_grid))  # (n, 6)
        wind, wind_rotor = hub_wind(
            case.wind,
            case.wind_mean,
            case.turbulence,
            case.ramp,
            case.duration,
            h,
            case.wind_seed,
            self.p.hub_height,
            rotor_radius=self.p.rna.rotor_radius,
        )
        if o.ramp_s > 0:
            tt = np.arange(n) * h
            fade = np.where(tt < o.ramp_s, 0.5 - 0.5 * np.cos(np.pi * tt / o.ramp_s), 1.0)
            wave = wave * fade
            f_wave = f_wave * fade[:, None]
            wind = wind[0] + (wind - wind[0]) * fade
            wind_rotor = wind_rotor[0] + (wind_rotor - wind_rotor[0]) * fade
        return n, wave, f_wave, wind, wind_rotor

    def _initial_state(
        self, case: LoadCase, o: SimulationOptions, wind_rotor: np.ndarray
    ) -> tuple[np.ndarray, dict, Controller | None]:
        """The state at t = 0, the rotor operating point it starts from and the controller."""
        x = np.zeros(self.n)
        if o.initial == "equilibrium":
            st = self.steady_state(float(wind_rotor[0]), case.current, aero=o.aero)
        else:
            st = {
                "q": np.zeros(NQ),
                "omega": 0.7906 if o.aero else 0.0,  # ElastoDyn RotSpeed 7.55 rpm
                "pitch": np.deg2rad(1.0),
                "torque": 0.0,
            }
        x[:NQ] = st["q"]
        if o.initial_offset is not None:
            x[:NQ] += np.asarray(o.initial_offset, float)
        x[2 * NQ] = float(st["omega"])
        ctrl = (
            Controller(
                self.p,
                o.dt,
                float(st["omega"]),
                float(wind_rotor[0]),
                float(st["pitch"]),
                float(st["torque"]),
            )
            if o.aero
            else None
        )
        return x, st, ctrl

    def _integrate(self, case, o, x, st, ctrl, wind_rotor, ex, etd) -> tuple:
        """The time loop: ETD2 steps of the state, the controller at every step (recorded)."""
        h, n = o.dt, ex.shape[0]
        phi, g0, g1 = etd
        g01 = g0 + g1
        torque, pitch = float(st["torque"]), float(st["pitch"])
        out_q = np.empty((n, NQ))
        out_qd = np.empty((n, NQ))
        out = {
            k: np.empty(n)
            for k in ("omega", "omega_dot", "pitch", "gen_torque", "thrust", "wind_rel")
        }
        r_prev = None
        slope = self.s.rna_rot_jacobian[1]
        for k in range(n):
            q = x[:NQ]
            qd = x[NQ : 2 * NQ]
            om = x[2 * NQ]
            r = np.empty(NQ + 1)
            r[:NQ] = self.residual_loads(q, qd, case.current, o.quadratic_drag)
            if o.aero:
                fa, q_aero, thrust, u_rel = self._rotor_loads(
                    qd, om, pitch, float(wind_rotor[k]), torque
                )
                r[:NQ] += fa
                r[NQ] = q_aero - torque
            else:
                thrust = u_rel = 0.0
                r[NQ] = 0.0
            out_q[k] = q
            out_qd[k] = qd
            out["omega"][k] = om
            out["omega_dot"][k] = r[NQ] / self.j_drive
            out["pitch"][k] = pitch
            out["gen_torque"][k] = torque
            out["thrust"][k] = thrust
            out["wind_rel"][k] = u_rel
            if r_prev is None:
                r_prev = r
            x = phi @ x + ex[k] + g01 @ r - g1 @ r_prev
            r_prev = r
            if ctrl is not None:
                torque, pitch = ctrl.step(
                    float(x[2 * NQ]),
                    float(wind_rotor[min(k + 1, n - 1)]),
                    float(slope @ x[NQ : 2 * NQ]),
                )
            if not math.isfinite(x[0]):
                raise ConfigError(f"the simulation of {case.dlc} diverged at t = {k * h:.2f} s.")
        return out_q, out_qd, out


def _wave_forcing(f_wave: np.ndarray, g0: np.ndarray, g1: np.ndarray) -> np.ndarray:
    """(n, n_x) exogenous wave forcing of each step with an exact first-order hold."""
    n = f_wave.shape[0]
    fw = np.zeros((n + 1, NQ + 1))
    fw[:n, :6] = f_wave
    fw[n, :6] = f_wave[-1]
    return fw[:n] @ g0.T + (fw[1:] - fw[:n]) @ g1.T

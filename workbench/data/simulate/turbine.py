"""Rotor aerodynamics (quasi-steady Cp/Ct surfaces) and a ROSCO-like controller.

Aerodynamics: thrust T = 1/2 rho pi R^2 Ct(lambda, beta) U_rel^2 and aerodynamic torque
Q = 1/2 rho pi R^3 Cq(lambda, beta) U_rel^2 with lambda = Omega R / U_rel, from the ROSCO
toolbox's IEA-15-240-RWT performance surfaces (36 pitch x 26 TSR, bilinear interpolation,
clamped at the table edges). U_rel is the hub-height wind minus the rotor apex velocity along
the shaft, so platform and tower motion feed back on thrust (aerodynamic damping). Quasi-steady:
no dynamic inflow, no rotor-averaging of turbulence, no tower shadow.

Controller: the structure of ROSCO 2.10 as configured by [DISCON] for this turbine —
second-order low-pass filtered generator speed; below rated, tip-speed-ratio tracking with a PI
torque loop on the filtered reference speed (VS_ControlMode 2); above rated, constant torque and
a gain-scheduled PI collective-pitch loop (PC_GS tables) with peak shaving (minimum pitch vs
estimated wind, PS_BldPitchMin), floating feedback of the nacelle pitch rate (Fl_Mode 2), rate
limits and the second-order pitch-actuator model (PA_Mode 2). Simplifications: the wind-speed
estimator (ROSCO's EKF) is replaced by the first-order low-pass filtered true hub wind; no
set-point smoother; no notch filters. The floating-feedback gain is applied with the sign that
damps platform pitch (pitch to feather when the nacelle moves downwind).
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from workbench.data.simulate.params import ControllerParams, SimulatorParams, tables


class RotorAero:
    """Quasi-steady rotor loads from the Cp/Ct/Cq surfaces (see module docstring)."""

    def __init__(self, p: SimulatorParams) -> None:
        t = tables()
        self.tsr0 = float(t["tsr"].values[0])
        self.dtsr = float(t["tsr"].values[1] - t["tsr"].values[0])
        self.ntsr = t.sizes["tsr"]
        self.pit0 = float(np.deg2rad(t["pitch"].values[0]))
        self.dpit = float(np.deg2rad(t["pitch"].values[1] - t["pitch"].values[0]))
        self.npit = t.sizes["pitch"]
        self.ct = t["Ct"].values.tolist()
        self.cq = t["Cq"].values.tolist()
        self.radius = p.rna.rotor_radius
        self.k_thrust = 0.5 * p.env.rho_air * math.pi * self.radius**2
        self.k_torque = self.k_thrust * self.radius

    def loads(self, u_rel: float, omega: float, pitch: float) -> tuple[float, float]:
        """Thrust and aerodynamic torque.

        Parameters
        ----------
        u_rel : float
            Rotor-effective wind relative to the rotor, m/s (floored at 0.5 m/s).
        omega : float
            Rotor speed, rad/s.
        pitch : float
            Collective blade pitch, rad.

        Returns
        -------
        tuple of float
            Thrust (N) and aerodynamic torque (N m).
        """
        u = u_rel if u_rel > 0.5 else 0.5
        lam = omega * self.radius / u
        x = (lam - self.tsr0) / self.dtsr
        y = (pitch - self.pit0) / self.dpit
        x = 0.0 if x < 0.0 else (self.ntsr - 1.000001 if x > self.ntsr - 1.000001 else x)
        y = 0.0 if y < 0.0 else (self.npit - 1.000001 if y > self.npit - 1.000001 else y)
        i, j = int(x), int(y)
        fx, fy = x - i, y - j
        ct, cq = self.ct, self.cq
        c_t = (1 - fx) * ((1 - fy) * ct[i][j] + fy * ct[i][j + 1]) + fx * (
            (1 - fy) * ct[i + 1][j] + fy * ct[i + 1][j + 1]
        )
        c_q = (1 - fx) * ((1 - fy) * cq[i][j] + fy * cq[i][j + 1]) + fx * (
            (1 - fy) * cq[i + 1][j] + fy * cq[i + 1][j + 1]
        )
        q2 = u * u
        return self.k_thrust * c_t * q2, self.k_torque * c_q * q2


def _interp(x: float, xp: list[float], fp: list[float]) -> float:
    """Scalar linear interpolation clamped at the ends (numpy.interp without array overhead)."""
    if x <= xp[0]:
        return fp[0]
    if x >= xp[-1]:
        return fp[-1]
    k = bisect.bisect_right(xp, x) - 1
    f = (x - xp[k]) / (xp[k + 1] - xp[k])
    return fp[k] + f * (fp[k + 1] - fp[k])


class _LPF1:
    """First-order low-pass filter, Tustin discretisation (ROSCO ``LPFilter``)."""

    __slots_state__ = ("x1", "y1")

    def __init__(self, corner: float, dt: float, x0: float) -> None:
        self.a1 = 2 + corner * dt
        self.a0 = corner * dt - 2
        self.b = corner * dt
        self.x1 = x0
        self.y1 = x0

    def __call__(self, x: float) -> float:
        y = (self.b * x + self.b * self.x1 - self.a0 * self.y1) / self.a1
        self.x1, self.y1 = x, y
        return y


class _LPF2:
    """Second-order low-pass filter, Tustin discretisation (ROSCO ``SecLPFilter``)."""

    __slots_state__ = ("x1", "x2", "y1", "y2")

    def __init__(self, corner: float, damping: float, dt: float, x0: float) -> None:
        w2 = (dt * corner) ** 2
        self.a2 = w2 + 4 + 4 * damping * corner * dt
        self.a1 = 2 * w2 - 8
        self.a0 = w2 + 4 - 4 * damping * corner * dt
        self.b2, self.b1, self.b0 = w2, 2 * w2, w2
        self.x1 = self.x2 = self.y1 = self.y2 = x0

    def __call__(self, x: float) -> float:
        y = (
            self.b2 * x
            + self.b1 * self.x1
            + self.b0 * self.x2
            - self.a1 * self.y1
            - self.a0 * self.y2
        ) / self.a2
        self.x2, self.x1 = self.x1, x
        self.y2, self.y1 = self.y1, y
        return y


class _HPF1:
    """First-order high-pass filter s / (s + w), Tustin discretisation (ROSCO ``HPFilter``)."""

    __slots_state__ = ("x1", "y1")

    def __init__(self, corner: float, dt: float, x0: float) -> None:
        k = 2.0 / dt
        self.c = k / (k + corner)
        self.d = (corner - k) / (k + corner)
        self.x1 = x0
        self.y1 = 0.0

    def __call__(self, x: float) -> float:
        y = self.c * (x - self.x1) - self.d * self.y1
        self.x1, self.y1 = x, y
        return y


class Controller:
    """ROSCO-like torque and collective-pitch controller (module docstring), stepped at dt.

    Parameters
    ----------
    p : SimulatorParams
        Parameters (controller constants, rotor radius, tables).
    dt : float
        Controller time step, s (the simulation step, as DISCON is called every step).
    omega0, wind0, pitch0, torque0 : float
        Initial rotor speed (rad/s), hub wind (m/s), pitch (rad) and generator torque (N m).
    """

    def __init__(
        self,
        p: SimulatorParams,
        dt: float,
        omega0: float,
        wind0: float,
        pitch0: float,
        torque0: float,
    ) -> None:
        c: ControllerParams = p.controller
        t = tables()
        self.c = c
        self.dt = dt
        self.radius = p.rna.rotor_radius
        self.gs_angles = t["pc_gs_angles"].values.tolist()
        self.gs_kp = t["pc_gs_kp"].values.tolist()
        self.gs_ki = t["pc_gs_ki"].values.tolist()
        self.ps_ws = t["ps_wind_speeds"].values.tolist()
        self.ps_min = t["ps_min_pitch"].values.tolist()
        self.speed_f = _LPF2(c.lpf_corner, c.lpf_damping, dt, omega0)
        self.wind_f = _LPF1(c.we_corner, dt, wind0)
        ref0 = min(max(c.tsr_opt * wind0 / self.radius, c.vs_min_speed), c.vs_rated_speed)
        self.ref_f = _LPF1(c.vs_ref_corner, dt, ref0)
        self.fl_lpf = _LPF2(c.fl_lpf_corner, 1.0, dt, 0.0)
        self.fl_hpf = _HPF1(c.fl_hpf_corner, dt, 0.0)
        self.act = _LPF2(c.pa_corner, c.pa_damping, dt, pitch0)
        self.i_vs = torque0
        self.i_pc = pitch0
        self.torque = torque0
        self.pitch_cmd = pitch0
        self.pitch = pitch0

    _FILTERS = ("speed_f", "wind_f", "ref_f", "fl_lpf", "fl_hpf", "act")
    _SCALARS = ("i_vs", "i_pc", "torque", "pitch_cmd", "pitch")

    def state(self) -> np.ndarray:
        """Every internal state (filter memories, integrators, outputs) as one vector."""
        vals: list[float] = []
        for name in self._FILTERS:
            f = getattr(self, name)
            vals += [getattr(f, a) for a in f.__slots_state__]
        vals += [getattr(self, a) for a in self._SCALARS]
        return np.array(vals, float)

    def set_state(self, v: np.ndarray) -> None:
        """Restore the internal state from :meth:`state`'s vector.

        Parameters
        ----------
        v : numpy.ndarray
            The vector.
        """
        i = 0
        for name in self._FILTERS:
            f = getattr(self, name)
            for a in f.__slots_state__:
                setattr(f, a, float(v[i]))
                i += 1
        for a in self._SCALARS:
            setattr(self, a, float(v[i]))
            i += 1

    def step(self, omega: float, wind: float, nacelle_pitch_rate: float) -> tuple[float, float]:
        """Advance the controller one step.

        Parameters
        ----------
        omega : float
            Measured rotor (= generator, direct drive) speed, rad/s.
        wind : float
            Rotor-effective wind speed fed to the wind-speed "estimator", m/s.
        nacelle_pitch_rate : float
            Nacelle fore-aft rotational velocity for the floating feedback, rad/s.

        Returns
        -------
        tuple of float
            Generator torque (N m) and actual blade pitch after the actuator (rad).
        """
        c, dt = self.c, self.dt
        om = self.speed_f(omega)
        u_est = self.wind_f(wind)
        # --- torque: TSR tracking below rated, constant rated torque above
        ref = self.ref_f(
            min(max(c.tsr_opt * u_est / self.radius, c.vs_min_speed), c.vs_rated_speed)
        )
        err = ref - om
        self.i_vs = min(max(self.i_vs + c.vs_ki * err * dt, 0.0), c.vs_rated_torque)
        tq = min(max(c.vs_kp * err + self.i_vs, 0.0), c.vs_rated_torque)
        dmax = c.vs_max_rate * dt
        tq = min(max(tq, self.torque - dmax), self.torque + dmax)
        self.torque = tq
        # --- pitch: gain-scheduled PI with peak shaving and floating feedback
        kp = _interp(self.pitch_cmd, self.gs_angles, self.gs_kp)
        ki = _interp(self.pitch_cmd, self.gs_angles, self.gs_ki)
        pmin = max(c.pc_min_pitch, _interp(u_est, self.ps_ws, self.ps_min))
        perr = c.vs_rated_speed - om
        self.i_pc = min(max(self.i_pc + ki * perr * dt, pmin), c.pc_max_pitch)
        cmd = kp * perr + self.i_pc
        fl = -c.fl_kp * self.fl_hpf(self.fl_lpf(nacelle_pitch_rate))
        cmd = min(max(cmd + fl, pmin), c.pc_max_pitch)
        rmax = c.pc_max_rate * dt
        cmd = min(max(cmd, self.pitch_cmd - rmax), self.pitch_cmd + rmax)
        self.pitch_cmd = cmd
        self.pitch = self.act(cmd)
        return tq, self.pitch

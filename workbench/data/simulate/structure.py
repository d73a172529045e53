"""Rigid platform + flexible tower + RNA: mass matrix, gravity, tower stiffness, load Jacobians.

Generalised coordinates q = [surge, sway, heave, roll, pitch, yaw, eta] (m, rad, m), where eta is
the tower-top fore-aft deflection of ElastoDyn's first fore-aft mode (TTDspFA). The model is
linear in the kinematics (small rotations) except for gravity, whose stiffness is the exact
Hessian of the potential energy at the undisplaced position, including the tower's axial
shortening under bending (gravity softening) and the RNA overhang.

Mass elements: the platform (mass, CM and inertia of [ED]); the tower as point masses at
``TowerParams.stations`` heights with ElastoDyn's distributed mass (TMassDen); the yaw bearing,
nacelle (NacCMxn/zn), hub and three blades lumped at the rotor apex (OverHang, ShftTilt,
Twr2Shft), with the rotor's polar inertia about the shaft and half of it about a diameter.
Approximations (vs ElastoDyn): one tower fore-aft mode, no side-side or second modes; rigid
blades lumped at the apex; no drivetrain torsion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.data.simulate.params import SimulatorParams, rotation_matrix, tables


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


@dataclass(frozen=True)
class Element:
    """A mass element: mass, undeformed position, inertia about its CM (body axes), mode data."""

    mass: float
    r0: np.ndarray  # (3,) position at q = 0
    inertia: np.ndarray  # (3, 3)
    shape: float  # fore-aft modal displacement per unit eta
    slope: float  # modal rotation about y per unit eta (rad/m)
    rel: np.ndarray  # (3,) offset from the tower top (RNA elements; zeros for the tower)
    shortening: float  # axial shortening coefficient: dz = -0.5 * shortening * eta^2


@dataclass(frozen=True)
class Structure:
    """Assembled structural model (see module docstring)."""

    mass_matrix: np.ndarray  # (7, 7) rigid body + tower, without hydrodynamic added mass
    gravity_stiffness: np.ndarray  # (7, 7) Hessian of the gravity potential at q = 0
    gravity_force: np.ndarray  # (7,) generalised gravity force at q = 0 (weight, overhang)
    tower_stiffness: float  # N/m, modal bending stiffness k = int EI (phi'')^2
    tower_damping: float  # N s/m, from the structural damping ratio
    total_mass: float  # kg
    apex: np.ndarray  # (3,) rotor apex position
    apex_jacobian: np.ndarray  # (3, 7) apex velocity = J qdot
    rna_rot_jacobian: np.ndarray  # (3, 7) RNA angular velocity = J qdot
    shaft_dir: np.ndarray  # (3,) unit vector along the shaft, downwind
    tower_top: float  # m
    hub_height: float  # m


def _mode(h: np.ndarray, coeffs: np.ndarray, deriv: int = 0) -> np.ndarray:
    """ElastoDyn polynomial mode shape sum_k c_k h^k (k = 2..6) and its derivatives in h."""
    out = np.zeros_like(h, dtype=float)
    for k, c in zip(range(2, 2 + coeffs.size), coeffs, strict=True):
        if deriv == 0:
            out += c * h**k
        elif deriv == 1:
            out += c * k * h ** (k - 1)
        else:
            out += c * k * (k - 1) * h ** (k - 2)
    return out


def _elements(p: SimulatorParams) -> tuple[list[Element], np.ndarray, float, float]:
    t = tables()
    tw = p.tower
    length = tw.top_height - tw.base_height
    coeffs = t["tower_fa_mode1"].values
    # tower: midpoint rule on `stations` cells
    n = tw.stations
    edges = np.linspace(0.0, 1.0, n + 1)
    h = 0.5 * (edges[1:] + edges[:-1])
    mu = np.interp(h, t["tower_station"].values, t["tower_mass_density"].values)
    dm = mu * length / n
    slope = _mode(h, coeffs, 1) / length
    hh = np.linspace(0.0, 1.0, 2001)
    cum = (
        np.concatenate(
            [
                [0.0],
                np.cumsum(
                    0.5
                    * (_mode(hh[1:], coeffs, 1) ** 2 + _mode(hh[:-1], coeffs, 1) ** 2)
                    * np.diff(hh)
                ),
            ]
        )
        / length
    )
    short_h = np.interp(h, hh, cum)
    elems = [
        Element(
            p.platform.mass,
            np.array([0.0, 0.0, p.platform.cm_z]),
            np.diag(p.platform.inertia),
            0.0,
            0.0,
            np.zeros(3),
            0.0,
        )
    ]
    for k in range(n):
        elems.append(
            Element(
                float(dm[k]),
                np.array([0.0, 0.0, tw.base_height + h[k] * length]),
                np.zeros((3, 3)),
                float(_mode(h[k : k + 1], coeffs)[0]),
                float(slope[k]),
                np.zeros(3),
                float(short_h[k]),
            )
        )
    # tower top: phi = 1, slope phi'(1)/L, shortening cum[-1]
    top_slope = float(_mode(np.array([1.0]), coeffs, 1)[0] / length)
    top_short = float(cum[-1])
    r = p.rna
    tilt = np.deg2rad(r.shaft_tilt_deg)
    apex_rel = np.array([r.overhang * np.cos(tilt), 0.0, r.twr2shft - r.overhang * np.sin(tilt)])
    rotor_mass = r.hub_mass + 3 * r.blade_mass
    j_rotor = r.drivetrain_inertia - r.generator_inertia
    rotor_inertia = np.diag([j_rotor, 0.5 * j_rotor, 0.5 * j_rotor])
    rna = [
        (r.yaw_bearing_mass, np.zeros(3), np.zeros((3, 3))),
        (
            r.nacelle_mass,
            np.array([r.nacelle_cm[0], 0.0, r.nacelle_cm[1]]),
            np.diag([0.0, r.nacelle_yaw_inertia, r.nacelle_yaw_inertia]),
        ),
        (rotor_mass, apex_rel, rotor_inertia),
    ]
    for m, rel, inertia in rna:
        r0 = np.array([0.0, 0.0, tw.top_height]) + rel
        elems.append(Element(m, r0, inertia, 1.0, top_slope, rel, top_short))
    # modal bending stiffness: k = int_0^L EI(z) (d2 phi/dz2)^2 dz
    ei = np.interp(hh, t["tower_station"].values, t["tower_fa_stiffness"].values)
    curv = _mode(hh, coeffs, 2) / length**2
    k_tower = float(np.trapezoid(ei * curv**2, hh) * length)
    return elems, apex_rel, k_tower, top_slope


def _jacobians(e: Element) -> tuple[np.ndarray, np.ndarray]:
    """Translational (3x7) and rotational (3x7) velocity Jacobians of an element."""
    jt = np.zeros((3, 7))
    jt[:, 0:3] = np.eye(3)
    jt[:, 3:6] = -_skew(e.r0)
    jt[:, 6] = e.shape * np.array([1.0, 0.0, 0.0]) + np.cross([0.0, e.slope, 0.0], e.rel)
    jr = np.zeros((3, 7))
    jr[:, 3:6] = np.eye(3)
    jr[1, 6] = e.slope
    return jt, jr


def _potential(elems: list[Element], q: np.ndarray, g: float) -> float:
    """Gravity potential sum m g z_i(q) with exact rotations and tower shortening."""
    rot = rotation_matrix(q[3], q[4], q[5])
    eta = q[6]
    v = 0.0
    for e in elems:
        # local = (undeformed tower point) + modal deflection and shortening + rotated RNA offset
        a = e.slope * eta
        ca, sa = np.cos(a), np.sin(a)
        rel_rot = np.array(
            [ca * e.rel[0] + sa * e.rel[2], e.rel[1], -sa * e.rel[0] + ca * e.rel[2]]
        )
        local = (
            e.r0 - e.rel + rel_rot + np.array([e.shape * eta, 0.0, -0.5 * e.shortening * eta**2])
        )
        v += e.mass * g * (q[2] + (rot @ local)[2])
    return v


def build_structure(p: SimulatorParams) -> Structure:
    """Assemble the structural model of the module docstring.

    Parameters
    ----------
    p : SimulatorParams
        Physical parameters.

    Returns
    -------
    Structure
        Mass matrix M (7x7), gravity stiffness and force, tower stiffness/damping, Jacobians.

    Notes
    -----
    M = sum_i m_i J_i^T J_i + R_i^T I_i R_i (kinetic energy of every element with the velocity
    Jacobians J_i, R_i); K_grav = d^2 V/dq^2 and F_grav = -dV/dq at q = 0 by central differences
    of V(q) = sum_i m_i g z_i(q).
    """
    elems, apex_rel, k_tower, top_slope = _elements(p)
    m = np.zeros((7, 7))
    for e in elems:
        jt, jr = _jacobians(e)
        m += e.mass * jt.T @ jt + jr.T @ e.inertia @ jr
    g = p.env.g
    hstep = 1e-4
    kg = np.zeros((7, 7))
    fg = np.zeros(7)
    v0 = _potential(elems, np.zeros(7), g)
    for i in range(7):
        ei = np.zeros(7)
        ei[i] = hstep
        vp, vm = _potential(elems, ei, g), _potential(elems, -ei, g)
        fg[i] = -(vp - vm) / (2 * hstep)
        kg[i, i] = (vp - 2 * v0 + vm) / hstep**2
        for j in range(i):
            ej = np.zeros(7)
            ej[j] = hstep
            vpp = _potential(elems, ei + ej, g)
            vpm = _potential(elems, ei - ej, g)
            vmp = _potential(elems, -ei + ej, g)
            vmm = _potential(elems, -ei - ej, g)
            kg[i, j] = kg[j, i] = (vpp - vpm - vmp + vmm) / (4 * hstep**2)
    rna = elems[-1]
    jt_apex, jr_rna = _jacobians(rna)
    tilt = np.deg2rad(p.rna.shaft_tilt_deg)
    shaft = np.array([np.cos(tilt), 0.0, -np.sin(tilt)])  # downwind along the nose-up shaft
    m_eta = m[6, 6]
    c_tower = 2.0 * p.tower.damping_ratio * np.sqrt(k_tower * m_eta)
    return Structure(
        mass_matrix=m,
        gravity_stiffness=kg,
        gravity_force=fg,
        tower_stiffness=k_tower,
        tower_damping=float(c_tower),
        total_mass=float(sum(e.mass for e in elems)),
        apex=rna.r0.copy(),
        apex_jacobian=jt_apex,
        rna_rot_jacobian=jr_rna,
        shaft_dir=shaft,
        tower_top=p.tower.top_height,
        hub_height=float(rna.r0[2]),
    )

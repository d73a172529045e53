"""Quasi-static catenary mooring from MoorPy (NREL), tabulated against surge offset.

MoorPy solves the three VolturnUS-S chains of [MD] (850 m, 0.333 m, 685 kg/m, EA 3.27e9 N,
fairleads 14 m below SWL at 58 m radius, anchors at 837.6 m radius and 200 m depth) quasi-
statically, with seabed contact. Calling it at every time step would be far too slow, so the
line forces are tabulated once per parameter set against platform surge (the direction of the
mean wind/wave loads), together with MoorPy's 6x6 coupled stiffness at each offset. In the
simulator the mooring load is the first-order expansion about the current surge position,

    F(q) = F_tab(x) - K_tab(x)[:, 1:6] q[1:6],

which keeps the strong stiffening with offset (7.2e4 N/m at rest, about 1.4e5 N/m at 20 m)
and the coupling terms, and is exact for pure surge. Line dynamics (MoorDyn's drag and
inertia) are not modelled.
"""

from __future__ import annotations

import numpy as np

from workbench.data.simulate.params import MooringParams, SimulatorParams


def _system(mp_params: MooringParams, env):
    import moorpy as mp

    ms = mp.System(depth=env.depth, rho=env.rho_water, g=env.g)
    d = mp_params.diameter
    w = (mp_params.mass_per_length - env.rho_water * np.pi / 4 * d**2) * env.g
    ms.lineTypes["main"] = dict(
        name="main",
        d_vol=d,
        m=mp_params.mass_per_length,
        EA=mp_params.ea,
        w=w,
        MBL=1e12,
        input_d=d,
        material="chain",
    )
    ms.addBody(-1, [0, 0, 0, 0, 0, 0])
    for fair, anch in zip(mp_params.fairleads, mp_params.anchors, strict=True):
        ms.addPoint(1, list(anch))
        ms.addPoint(1, list(fair))
        ms.bodyList[0].attachPoint(len(ms.pointList), list(fair))
        ms.addLine(
            mp_params.line_length, "main", pointA=len(ms.pointList) - 1, pointB=len(ms.pointList)
        )
    ms.initialize()
    return ms


def mooring_table(p: SimulatorParams) -> dict[str, np.ndarray]:
    """Tabulate mooring force and stiffness against surge.

    Parameters
    ----------
    p : SimulatorParams
        Simulator parameters (mooring geometry and environment).

    Returns
    -------
    dict
        ``surge`` (n,), ``force`` (n, 6) in N and N m on the platform reference point, and
        ``stiffness`` (n, 6, 6), MoorPy's coupled stiffness -dF/dq.
    """
    start, stop, step = p.mooring.surge_table
    xs = np.arange(start, stop + 0.5 * step, step)
    ms = _system(p.mooring, p.env)
    body = ms.bodyList[0]
    force = np.zeros((xs.size, 6))
    stiff = np.zeros((xs.size, 6, 6))
    for i, x in enumerate(xs):
        body.setPosition([x, 0, 0, 0, 0, 0])
        ms.solveEquilibrium()
        force[i] = body.getForces(lines_only=True)
        stiff[i] = ms.getCoupledStiffness(lines_only=True)
    return {"surge": xs, "force": force, "stiffness": stiff}

"""The built-in reduced-physics simulator of the IEA-15MW on the VolturnUS-S.

An approximation of OpenFAST (see :mod:`workbench.data.simulate.model` for what it has and
lacks), used as the embedded default data source so that everything runs on a fresh machine.
:func:`simulate_record` turns one load case into a record dataset of the signal schema.
"""

from __future__ import annotations

import hashlib
from functools import cache
from importlib import resources

import numpy as np
import xarray as xr

from workbench.data.cases import LoadCase
from workbench.data.schema import DISPLACEMENTS, DT, make_record
from workbench.data.simulate.model import FOWTModel, SimulationOptions
from workbench.data.simulate.params import SimulatorParams
from workbench.errors import ConfigError

__all__ = [
    "FOWTModel",
    "SimulationOptions",
    "SimulatorParams",
    "generator_version",
    "simulate_record",
]

#: Bumped by hand when the physics change in a way the source hash would not show.
PHYSICS_VERSION = "1"


@cache
def generator_version() -> str:
    """Version string of the simulator: physics version + hash of its sources and tables.

    Any edit of the simulator's code or tables changes it, so cached records are never stale.
    """
    h = hashlib.sha256()
    pkg = resources.files("workbench.data.simulate")
    for name in sorted(p.name for p in pkg.iterdir() if p.name.endswith((".py", ".nc"))):
        h.update(name.encode())
        h.update(pkg.joinpath(name).read_bytes())
    return f"builtin-{PHYSICS_VERSION}+{h.hexdigest()[:12]}"


_RAD = 180.0 / np.pi
_RPM = 30.0 / np.pi


def simulate_record(
    case: LoadCase,
    params: SimulatorParams | None = None,
    options: SimulationOptions | None = None,
    model: FOWTModel | None = None,
) -> xr.Dataset:
    """Simulate one load case and return it as a record of the signal schema.

    Parameters
    ----------
    case : LoadCase
        The environment.
    params : SimulatorParams, optional
        Physics parameters (default: the deck's values).
    options : SimulationOptions, optional
        Simulation switches.
    model : FOWTModel, optional
        A prebuilt model for ``params`` (saves the set-up when simulating many cases).

    Returns
    -------
    xarray.Dataset
        16 states, 2 inputs and auxiliary channels (blade pitch, generator torque and power,
        rotor thrust, rotor-relative wind) at 40 Hz over the case's duration; the derivative
        states come from the model's own state (exact), not from differencing.
    """
    o = options or SimulationOptions()
    if abs(o.dt - DT) > 1e-12:
        raise ConfigError(
            f"records are sampled at 40 Hz: the simulation step must be {DT} s, "
            f"got {o.dt!r} s (use FOWTModel.simulate for other steps)."
        )
    m = model or FOWTModel(params)
    r = m.simulate(case, o)
    q, qd = r["q"], r["qd"]
    scale = np.array([1, 1, 1, _RAD, _RAD, _RAD, 1.0])
    ch: dict[str, np.ndarray] = {}
    for j, name in enumerate(DISPLACEMENTS[:7]):
        ch[name] = q[:, j] * scale[j]
    ch["RotSpeed"] = r["omega"] * _RPM
    for j, name in enumerate(DISPLACEMENTS[:7]):
        ch[f"{name}_dot"] = qd[:, j] * scale[j]
    ch["RotSpeed_dot"] = r["omega_dot"] * _RPM
    ch["Wave1Elev"] = r["wave"]
    ch["Wind1VelX"] = r["wind"]
    ch["BldPitch1"] = r["pitch"] * _RAD
    ch["GenTq"] = r["gen_torque"] / 1e3
    ch["RotThrust"] = r["thrust"] / 1e3
    ch["GenPwr"] = r["gen_torque"] * r["omega"] * m.p.rna.generator_efficiency / 1e3
    ch["RtVAvgxh"] = r["wind_rel"]
    exact = {f"{n}_dot": {"derivative_method": "model state (exact)"} for n in DISPLACEMENTS[:7]}
    exact["RotSpeed_dot"] = {
        "derivative_method": "model right-hand side (aerodynamic - generator torque) / inertia"
    }
    exact["RotThrust"] = {
        "comment": "aerodynamic thrust only (OpenFAST's RotThrust also carries "
        "the rotor weight component along the tilted shaft)"
    }
    attrs = {
        "title": f"built-in simulator record, {case.dlc}",
        "source": "builtin",
        "generator": "workbench built-in FOWT simulator (approximation of OpenFAST)",
        "generator_version": generator_version(),
        "dlc": case.dlc,
        "description": case.description,
        "wave_seed": case.wave_seed,
        "wind_seed": case.wind_seed,
        "comment": "Reduced-physics approximation of OpenFAST; see workbench.data.simulate.model.",
    }
    return make_record(r["time"], ch, attrs, exact)

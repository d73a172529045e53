"""Baselines the data-driven filters are compared with.

:mod:`workbench.baselines.physics` — the physics-model Kalman filter on the built-in simulator's
own linearisation: causal by default (``physics_kf``), and the oracle variant with whole-record
inputs (``physics_oracle``). :mod:`workbench.baselines.inputs` — its causal input filters.
:mod:`workbench.baselines.naive` — baselines with no turbine model at all: a constant-velocity
(kinematic) KF per degree of freedom, a random-walk KF and a causal low-pass.
:mod:`workbench.baselines.settings` — :class:`BaselineSettings`, which of them run and their
parameters (the ``baseline`` config block).
"""

from workbench.baselines.naive import (
    NAIVE,
    NaiveSettings,
    kinematic_kf,
    lowpass,
    naive_estimates,
    random_walk_kf,
)
from workbench.baselines.physics import (
    PhysicsBaseline,
    PhysicsDesign,
    PhysicsModel,
    PhysicsSettings,
    physics_estimates,
)
from workbench.baselines.settings import BaselineSettings

__all__ = [
    "NAIVE",
    "BaselineSettings",
    "NaiveSettings",
    "kinematic_kf",
    "lowpass",
    "naive_estimates",
    "random_walk_kf",
    "PhysicsBaseline",
    "PhysicsDesign",
    "PhysicsModel",
    "PhysicsSettings",
    "physics_estimates",
]

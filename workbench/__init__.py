"""FOWT digital-twin estimation workbench.

W-DMD + ASTKF state estimation of a floating offshore wind turbine (IEA-15MW on the UMaine
VolturnUS-S), after Xie et al. (2025), J. Mar. Sci. Eng. 13, 1981. The package is layered
one way: ``data`` -> ``models`` -> ``filters`` -> ``estimate`` -> ``results`` -> ``report``.
"""

__version__ = "0.1.0"

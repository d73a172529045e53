"""Published reference numbers the workbench prints beside its own.

``paper.json`` holds numbers transcribed from Xie et al. (2025), "A Joint Method on Dynamic
States Estimation for Digital Twin of Floating Offshore Wind Turbines", J. Mar. Sci. Eng. 13(10),
1981, https://doi.org/10.3390/jmse13101981 (open access, CC BY 4.0), as restated in the
workbench spec ``paper_results.md``.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources


@cache
def paper() -> dict:
    """The paper's published numbers (see module docstring for the citation)."""
    return json.loads(resources.files("workbench.reference").joinpath("paper.json").read_text())

"""Shared test data and helpers (imported by conftest.py and by test modules)."""

from __future__ import annotations

import numpy as np

from controllers.model import kinematics
from controllers.model.params import Params

SEED = 20210601  # every random draw in the suite derives from this

# Two alternative parameter sets that pass Params validation but differ from Table 1 in every
# geometric and elastic value (L, K, free lengths, elongations, strokes, lp).
ALT_A = Params(
    L=0.220, K=400.0, l0b=0.120, delta_eb=0.160, l0c=0.080, delta_ec=0.140, lp=0.015, mb=0.20,
    mp=0.30, rho_b_min=0.180, rho_b_max=0.450, rho_c_min=0.030, rho_c_max=0.190, damping=10.0,
)  # fmt: skip
ALT_B = Params(
    L=0.180, K=100.0, l0b=0.160, delta_eb=0.100, l0c=0.120, delta_ec=0.050, lp=0.025, mb=0.30,
    mp=0.20, rho_b_min=0.230, rho_b_max=0.400, rho_c_min=0.060, rho_c_max=0.130, damping=5.0,
)  # fmt: skip
PARAM_SETS = {"table1": Params(), "alt_a": ALT_A, "alt_b": ALT_B}


def draw_admissible(params: Params, n: int, seed: int = SEED) -> np.ndarray:
    """n seeded admissible configurations [m], uniform in the joint box, shape (n, 4)."""
    return kinematics.sample_admissible(params, n, np.random.default_rng(seed))


def si_settings(law: str, **keys):
    """The settings of a registered law from SI values (``units = "si"``): the paper's gains
    (``P``) and k (for the chosen cost) in SI unless given; the other keys as in a scenario's
    ``[controller]``."""
    from controllers.laws import registry, units

    cls = registry.law_entry(law).settings
    table = {"units": "si", "P": units.PAPER_GAINS_SI, **keys}
    if "k" in cls.specs() and "k" not in keys:
        table["k"] = units.k_from_paper(units.PAPER_K, keys.get("cost", cls.default("cost")))
    return cls.from_mapping(table)

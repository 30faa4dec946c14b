"""Shared test data and helpers (imported by conftest.py and by test modules)."""

from __future__ import annotations

import math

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


def circle_intersection(P, r1: float, Q, r2: float) -> np.ndarray:
    """The intersection of circles (P, r1) and (Q, r2) on the left of the directed line P -> Q."""
    P, Q = np.asarray(P, dtype=float), np.asarray(Q, dtype=float)
    d = math.dist(P, Q)
    ex = (Q - P) / d
    ey = np.array([-ex[1], ex[0]])
    x = (d * d + r1 * r1 - r2 * r2) / (2.0 * d)
    y = math.sqrt(r1 * r1 - x * x)
    return P + x * ex + y * ey


def draw_admissible(params: Params, n: int, seed: int = SEED) -> np.ndarray:
    """n seeded admissible configurations [m], uniform in the joint box, shape (n, 4)."""
    return kinematics.sample_admissible(params, n, np.random.default_rng(seed))


def loaded_equilibria(
    robot, load, mass, n: int, seed: int = SEED, margin: float = 0.0, draws: int = 6
) -> list:
    """Up to n seeded (q, loaded equilibrium) pairs whose loaded equilibrium exists and is
    admissible, from draws x n admissible configurations (either robot)."""
    from controllers.model import robots
    from controllers.model.equilibrium import NoEquilibriumError, equilibrium_loaded

    out = []
    rng = np.random.default_rng(seed)
    for q in robots.sample_admissible(robot, draws * n, rng, margin):
        try:
            eq = equilibrium_loaded(q, robot, load, mass)
        except NoEquilibriumError:
            continue
        if not eq.problems:
            out.append((q, eq))
        if len(out) == n:
            break
    return out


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


# --- stacks of crosses (controllers.model.stack) -------------------------------------------


def _stack_data():
    """Test stacks as robot-file data: every stack type, N = 1 to 6, both orders."""
    from controllers.model.stack import Stack

    paper = Stack.from_params(Params()).to_dict()
    bars, cables = paper["stage"]

    def scaled(stage, f, **changes):
        """A stage with every length scaled by f (stiffness as is)."""
        out = dict(stage)
        for k in ("l0", "delta", "rho_min", "rho_max", "rail_half_width", "L"):
            if k in out:
                out[k] = out[k] * f
        return out | changes

    mid = {"mass": 0.25, "lp": 0.02}
    plat = {"mass": 0.25}
    table = {
        "bars1": [bars],
        "cables1": [cables],
        "bars_cables": [bars, cables | {"K": 300.0}],
        "cables_bars": [cables, bars],
        "bars_cables_cables": [scaled(bars, 0.7), scaled(cables, 0.8), scaled(cables, 0.6)],
        "tapered3": [cables, scaled(cables, 0.8, K=200.0), scaled(cables, 0.64, K=160.0)],
        "four": [scaled(bars, 0.6), scaled(cables, 0.7), scaled(bars, 0.5), scaled(cables, 0.6)],
        "six": [scaled(cables, 0.5)] * 6,
    }
    return {k: {"stage": [dict(s) for s in v], "intermediate": [dict(mid) for _ in v[1:]],
                "platform": dict(plat)}
            for k, v in table.items()}  # fmt: skip


def stacks():
    """The test stacks by name (``controllers.model.stack.Stack``)."""
    from controllers.model.robotfile import stack_from_mapping

    return {k: stack_from_mapping(v) for k, v in _stack_data().items()}


def independent_stack_pose(q, stack) -> np.ndarray:
    """[x, y, phi] of O_m by circle intersections, cross by cross, in the base frame.

    Each cross's bottom nodes sit on the rail below at -side/2 and +side/2 of its centre
    (side s of Eq. 1 or a of Eq. 2); its top nodes are where its bars and sides meet (bars:
    A_bot-A_top = s, B_bot-A_top = rho_2, A_bot-B_top = rho_1, B_bot-B_top = s; cables:
    A_bot-A_top = rho_1, B_bot-A_top = L, A_bot-B_top = L, B_bot-B_top = rho_2); the next
    rail is 2 lp along the normal of A_top B_top.
    """
    o = np.zeros(2)  # the rail centre
    ex, ey = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    for k, s in enumerate(stack.stages):
        r1, r2 = float(q[2 * k]), float(q[2 * k + 1])
        side = math.sqrt(s.L**2 - r1 * r2) if s.is_cables else 0.5 * math.hypot(r1, r2)
        A, B = o - 0.5 * side * ex, o + 0.5 * side * ex
        if s.is_cables:
            At, Bt = circle_intersection(A, r1, B, s.L), circle_intersection(A, s.L, B, r2)
        else:
            At, Bt = circle_intersection(A, side, B, r2), circle_intersection(A, r1, B, side)
        o = 0.5 * (At + Bt)
        ex = (Bt - At) / math.dist(At, Bt)
        ey = np.array([-ex[1], ex[0]])
        if k < stack.n_stages - 1:
            o = o + 2.0 * stack.intermediates[k].lp * ey
    return np.array([o[0], o[1], math.atan2(ex[1], ex[0])])

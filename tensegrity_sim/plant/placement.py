"""Joint values that place every body of the generated model at an equilibrium.

The model's joints (``tensegrity_sim.plant.mjcf``) are set from the analytic geometry: at the
gravity-free equilibrium of q (Eqs. 1-2, ``kinematics.nodes``) or at any coordinates z of
``controllers.model.coordinates`` (e.g. the loaded equilibrium). ``Plant.reset`` writes them to
qpos. Numpy only.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.model import kinematics, stack_coordinates, stack_kinematics
from controllers.model.coordinates import body_frames
from controllers.model.params import Params
from controllers.model.stack import Stack
from controllers.model.stack_names import stage_names

__all__ = ["joints_at", "joints_at_stack", "joints_at_stack_z", "joints_at_z"]


def _angle(v) -> float:
    return math.atan2(float(v[1]), float(v[0]))


def joints_at(q: np.ndarray, params: Params) -> dict[str, float]:
    """Joint values [m, rad] placing every body at the analytic equilibrium of q [m], (4,)."""
    n = kinematics.nodes(q, params)
    s = kinematics.bar_cross_side(q[0], q[1])
    a = kinematics.cable_cross_spring(q[2], q[3], params.L)
    th1, th2 = _angle(n.B2 - n.A1), _angle(n.A2 - n.B1)
    g1, g2 = _angle(n.B4 - n.A3), _angle(n.A4 - n.B3)
    phi = _angle(n.B4 - n.A4)
    return {
        "rail_a1": -s / 2, "rail_b1": s / 2,
        "hinge_b1": th1, "hinge_b2": th2, "bar_b1": q[0], "bar_b2": q[1],
        "hinge_mid": -th1, "rail_b2": s / 2, "rail_a2": -s / 2,
        "rail_a3": -a / 2, "rail_b3": a / 2,
        "hinge_bar_c1": g1, "hinge_bar_c2": g2,
        "hinge_platform": phi - g1, "rail_b4": a / 2, "rail_a4": -a / 2,
    }  # fmt: skip


def joints_at_z(z: np.ndarray, params: Params) -> dict[str, float]:
    """Joint values [m, rad] placing every body as the coordinates z [m], shape (12,)
    (``controllers.model.coordinates.COORDINATES``)."""
    fr = body_frames(z, params)
    pts = {k: fr[b][0] for k, b in (("A1", "node_a1"), ("B1", "node_b1"),
           ("A2", "node_a2"), ("B2", "bar_b1_rod"), ("A3", "node_a3"), ("B3", "node_b3"),
           ("A4", "node_a4"), ("B4", "platform"), ("Ob", "intermediate"),
           ("Om", "platform"))}  # fmt: skip
    um, up = fr["intermediate"][1], fr["platform"][1]
    B4 = fr["bar_c1"][0] + params.L * fr["bar_c1"][1]
    Oc = fr["intermediate"][0] + 2 * params.lp * np.array([-um[1], um[0]])
    th1, th2 = _angle(pts["B2"] - pts["A1"]), _angle(pts["A2"] - pts["B1"])
    mid = _angle(um)
    g1, g2 = _angle(B4 - pts["A3"]), _angle(pts["A4"] - pts["B3"])
    return {
        "rail_a1": float(pts["A1"][0]), "rail_b1": float(pts["B1"][0]),
        "hinge_b1": th1, "hinge_b2": th2, "bar_b1": float(z[0]), "bar_b2": float(z[1]),
        "hinge_mid": mid - th1, "rail_b2": float((pts["B2"] - pts["Ob"]) @ um),
        "rail_a2": float((pts["A2"] - pts["Ob"]) @ um),
        "rail_a3": float((pts["A3"] - Oc) @ um), "rail_b3": float((pts["B3"] - Oc) @ um),
        "hinge_bar_c1": g1 - mid, "hinge_bar_c2": g2 - mid,
        "hinge_platform": _angle(up) - g1, "rail_b4": float((B4 - pts["Om"]) @ up),
        "rail_a4": float((pts["A4"] - pts["Om"]) @ up),
    }  # fmt: skip


def joints_at_stack(q: np.ndarray, stack: Stack) -> dict[str, float]:
    """Joint values [m, rad] placing every body of a stack's model at the gravity-free
    equilibrium of q [m], shape (2N,) (``stack_kinematics.nodes``; ``joints_at``, stage by
    stage: the bottom nodes at -+side/2 on the rail below, each bar's hinge at its angle from
    that rail, bar 1's tip carrying the part above at its top rail's angle)."""
    out: dict[str, float] = {}
    parts = zip(stack.stages, stage_names(stack), stack_kinematics.nodes(q, stack), strict=True)
    for k, (st, nm, g) in enumerate(parts):
        half = g.side / 2
        th1, th2 = _angle(g.B_top - g.A_bot), _angle(g.A_top - g.B_bot)
        out |= _stage_joints(st, nm, (th1 - g.theta_bot, th2 - g.theta_bot, g.theta_top - th1),
                             (-half, half, -half, half), q[2 * k : 2 * k + 2])  # fmt: skip
    return out


def joints_at_stack_z(z: np.ndarray, stack: Stack) -> dict[str, float]:
    """Joint values [m, rad] placing every body of a stack's model as the coordinates z [m],
    shape (n_z,) of ``controllers.model.stack_coordinates`` (e.g. the loaded equilibrium):
    ``joints_at_stack`` with each node's place on its rail and each rail's angle from z."""
    out: dict[str, float] = {}
    z = np.asarray(z, dtype=float)
    parts = zip(stack.stages, stage_names(stack), stack_coordinates.points(z, stack), strict=True)
    for k, (st, nm, p) in enumerate(parts):
        tb, tt = _angle(p["u_bot"]), _angle(p["u_top"])
        th1, th2 = _angle(p["B_top"] - p["A_bot"]), _angle(p["A_top"] - p["B_bot"])
        rails = [float((p[n] - p[o]) @ p[u]) for n, o, u in (
            ("A_bot", "O_bot", "u_bot"), ("B_bot", "O_bot", "u_bot"),
            ("A_top", "O_top", "u_top"), ("B_top", "O_top", "u_top"))]  # fmt: skip
        out |= _stage_joints(st, nm, (th1 - tb, th2 - tb, tt - th1), rails, z[2 * k : 2 * k + 2])
    return out


def _stage_joints(st, nm, angles, rails, rho) -> dict[str, float]:
    """One stage's joints: its bars' hinges and the component's hinge [rad] (``angles``), the
    nodes' places on their rails [m] (A_bot, B_bot, A_top, B_top), a bar stage's lengths."""
    out = {nm.hinges[0]: angles[0], nm.hinges[1]: angles[1], nm.component_hinge: angles[2],
           f"rail_{nm.a_bot}": rails[0], f"rail_{nm.b_bot}": rails[1],
           f"rail_{nm.a_top}": rails[2], f"rail_{nm.b_top}": rails[3]}  # fmt: skip
    if not st.is_cables:
        out[nm.drives[0]], out[nm.drives[1]] = float(rho[0]), float(rho[1])
    return out

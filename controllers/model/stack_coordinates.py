"""A stack's generalised coordinates z: every point, body frame and tendon from them.

The paper's 12 coordinates (``controllers.model.coordinates``), stage by stage. A stack's
model has per cross two actuated lengths, Eq. 4's free sides (a bar cross: its bottom side
and its two side springs, L_AB_bot, L_AA, L_BB; a cable cross: its bottom side L_AB_bot) and
two rail shifts (the bottom nodes' midpoint from the centre of the rail below, the centre of
the rail above from the top nodes' midpoint), so n_z = 4N + 3 N_bars + N_cables. Order: the 2N
actuated lengths, then the free sides stage by stage, then the shifts stage by stage (bottom,
top): for the paper's robot exactly ``COORDINATES``. Every position is complex-analytic in z
(circle intersections), so first derivatives are complex steps (``cs_jacobian``). The
small-motion model ``controllers.model.dynamics`` is written on them for any robot, and the
paper's 12-coordinate geometry (``controllers.model.coordinates``) is this one with the paper's
names (``controllers.model.stack_names``). Numpy only.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from controllers.model.stack import Robot, Stack, as_stack
from controllers.model.stack_names import stage_names

__all__ = [
    "Layout",
    "angle_jacobian",
    "body_frames",
    "cs_jacobian",
    "layout",
    "points",
    "pose",
    "pose_jacobian",
    "tendon_lengths",
    "tendon_table",
]

_H_CS = 1e-30  # complex step


class Layout(NamedTuple):
    """Where each stage's coordinates are in z.

    Attributes:
        n_z: Number of coordinates.
        free: Per stage the indices of its free sides (3 for bars, 1 for cables).
        shifts: Per stage the indices of its (bottom, top) rail shifts.
    """

    n_z: int
    free: tuple[tuple[int, ...], ...]
    shifts: tuple[tuple[int, int], ...]


@functools.lru_cache(maxsize=64)
def _stack(robot: Robot) -> Stack:
    """The robot as a stack, built once per robot (``Params`` and ``Stack`` are frozen)."""
    return as_stack(robot)


def layout(robot: Robot) -> Layout:
    """The coordinates' layout of a robot (``Layout``)."""
    stack = _stack(robot)
    i = stack.n_actuators
    free = []
    for s in stack.stages:
        k = 1 if s.is_cables else 3
        free.append(tuple(range(i, i + k)))
        i += k
    shifts = tuple((i + 2 * k, i + 2 * k + 1) for k in range(stack.n_stages))
    return Layout(i + 2 * stack.n_stages, tuple(free), shifts)


def _v(x, y):
    return np.stack(np.broadcast_arrays(x, y), axis=-1)


def _unit(v):
    """v / |v| along the last axis (complex-analytic: no abs)."""
    return v / np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2)[..., None]


def _normal(u):
    """u turned by +90 degrees (counter-clockwise)."""
    return _v(-u[..., 1], u[..., 0])


def _meet(P, u, n, d, r_p, r_q):
    """The point at distance r_p from P and r_q from P + d u, on the n side: P + x u + y n."""
    x = (d * d + r_p * r_p - r_q * r_q) / (2 * d)
    return P + x[..., None] * u + np.sqrt(r_p * r_p - x * x)[..., None] * n


def points(z: np.ndarray, robot: Robot) -> list[dict[str, np.ndarray]]:
    """Each stage's nodes, rail centres and rail axes for coordinates z (..., n_z).

    Args:
        z: Coordinates [m], shape (..., n_z); complex allowed.
        robot: The paper's ``Params`` or a ``Stack``.

    Returns:
        Per stage a dict: A_bot, B_bot, A_top, B_top, O_bot, O_top [m] and the unit rail axes
        u_bot, u_top, each shape (..., 2).
    """
    stack = _stack(robot)
    lay = layout(robot)
    z = np.asarray(z)
    o = np.zeros((*z.shape[:-1], 2), dtype=z.dtype)  # the rail centre below
    u = np.zeros_like(o)
    u[..., 0] = 1.0
    out = []
    for k, s in enumerate(stack.stages):
        r1, r2 = z[..., 2 * k], z[..., 2 * k + 1]
        f = [z[..., i] for i in lay.free[k]]
        sb, st = (z[..., i] for i in lay.shifts[k])
        n = _normal(u)
        d = f[0]
        A = o + (sb - d / 2)[..., None] * u
        B = o + (sb + d / 2)[..., None] * u
        if s.is_cables:  # A_top on circles (A, rho_1), (B, L); B_top on (A, L), (B, rho_2)
            At, Bt = _meet(A, u, n, d, r1, s.L), _meet(A, u, n, d, s.L + 0 * d, r2)
        else:  # A_top on circles (A, L_AA), (B, rho_2); B_top on (A, rho_1), (B, L_BB)
            At, Bt = _meet(A, u, n, d, f[1], r2), _meet(A, u, n, d, r1, f[2])
        ut = _unit(Bt - At)
        Ot = 0.5 * (At + Bt) + st[..., None] * ut
        out.append(dict(A_bot=A, B_bot=B, A_top=At, B_top=Bt, O_bot=o, O_top=Ot,
                        u_bot=u, u_top=ut))  # fmt: skip
        if k < stack.n_stages - 1:
            o, u = Ot + 2 * stack.intermediates[k].lp * _normal(ut), ut
    return out


def body_frames(z: np.ndarray, robot: Robot) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every body's anchor point and unit axis for coordinates z (the MJCF bodies' frames:
    nodes on their rail's axis, bars along themselves from their bottom node (a telescope's
    rod anchored at its tip), each component at its lower rail centre along its rail).

    Returns:
        Body name (``controllers.model.stack_names``) -> (anchor [m], unit axis), (..., 2).
    """
    out = {}
    stages = _stack(robot).stages
    for st, nm, p in zip(stages, stage_names(robot), points(z, robot), strict=True):
        out[f"node_{nm.a_bot}"] = (p["A_bot"], p["u_bot"])
        out[f"node_{nm.b_bot}"] = (p["B_bot"], p["u_bot"])
        out[f"node_{nm.a_top}"] = (p["A_top"], p["u_top"])
        for bar, start, tip in ((nm.bars[0], "A_bot", "B_top"), (nm.bars[1], "B_bot", "A_top")):
            axis = _unit(p[tip] - p[start])
            if st.is_cables:
                out[bar] = (p[start], axis)
            else:
                out[f"{bar}_sleeve"] = (p[start], axis)
                out[f"{bar}_rod"] = (p[tip], axis)
        out[nm.component] = (p["O_top"], p["u_top"])
    return out


def _tendon_ends(stack: Stack) -> list[tuple[int, str, str, str]]:
    """(stage, kind, end, end) of every tendon: half springs, side springs, then cables."""
    out = []
    for k in range(stack.n_stages):
        out += [(k, "half", "A_bot", "O_bot"), (k, "half", "O_bot", "B_bot"),
                (k, "half", "A_top", "O_top"), (k, "half", "O_top", "B_top")]  # fmt: skip
    for k, s in enumerate(stack.stages):
        if not s.is_cables:
            out += [(k, "side", "A_bot", "A_top"), (k, "side", "B_bot", "B_top")]
    for k, s in enumerate(stack.stages):
        if s.is_cables:
            out += [(k, "cable", "A_bot", "A_top"), (k, "cable", "B_bot", "B_top")]
    return out


def tendon_table(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stiffness [N/m], free length [m] and damping [N s/m] of the spring tendons (those of
    ``tendon_lengths`` before the cables): the halves of a split side 2K, l0/2, 2c, the side
    springs K, l0, c, with each stage's own values."""
    k, l0, c = [], [], []
    stack = _stack(robot)
    for i, kind, _, _ in _tendon_ends(stack):
        s = stack.stages[i]
        if kind != "cable":
            f = 2.0 if kind == "half" else 1.0
            k.append(f * s.K)
            l0.append(s.l0 / f)
            c.append(f * s.damping)
    return np.array(k), np.array(l0), np.array(c)


def tendon_lengths(z: np.ndarray, robot: Robot) -> np.ndarray:
    """Lengths of the spring tendons, then the cables (each cable stage's 1, 2) [m], (..., T)."""
    pts = points(np.asarray(z), robot)
    out = [pts[i][b] - pts[i][a] for i, _, a, b in _tendon_ends(_stack(robot))]
    return np.stack([np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2) for v in out], axis=-1)


def pose(z: np.ndarray, robot: Robot) -> np.ndarray:
    """Pose [x, y, phi] of O_m ([m], [m], [rad]) for real coordinates z, shape (n_z,)."""
    p = points(z, robot)[-1]
    om, up = p["O_top"], p["u_top"]
    return np.array([om[0], om[1], np.arctan2(up[1], up[0])])


def cs_jacobian(fun, z0: np.ndarray) -> np.ndarray:
    """d fun / dz at z0 by complex step: fun maps (..., n_z) -> (..., k); returns (k, n_z)."""
    n = len(z0)
    Z = z0.astype(complex) + 1j * _H_CS * np.eye(n)
    return np.imag(fun(Z)).T / _H_CS


def pose_jacobian(z: np.ndarray, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The pose of O_m and D = d pose / dz at real coordinates z, shapes (3,) and (3, n_z)."""

    def om_up(Z):
        p = points(Z, robot)[-1]
        return np.concatenate([p["O_top"], p["u_top"]], axis=-1)

    P0 = om_up(np.asarray(z, dtype=float))
    dP = cs_jacobian(om_up, np.asarray(z, dtype=float))
    D = np.vstack([dP[:2], angle_jacobian(P0[2:], dP[2:])])
    return np.array([P0[0], P0[1], np.arctan2(P0[3], P0[2])]), D


def angle_jacobian(u: np.ndarray, du: np.ndarray) -> np.ndarray:
    """d(angle of u)/dz [rad per unit z] from u (2,) and du/dz (2, n_z): u x du / |u|^2."""
    return (u[0] * du[1] - u[1] * du[0]) / (u @ u)

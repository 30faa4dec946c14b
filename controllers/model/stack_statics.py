"""Statics of a stack, cross by cross: spring lengths and ranges, tensions, the potential
energy, admissibility and admissible sampling.

Each cross is the paper's (Eqs. 1-4 within the stage, its own K, l0, delta): a bar cross is a
rhombus of side s (Eq. 1) with four springs at K (s - l0), a cable cross an isosceles
trapezoid with two springs of length a (Eq. 2) at K (a - l0); the force densities of
``controllers.model.statics.tensions`` give the bars' and cables' forces. A configuration is
admissible when every actuator is within its stroke, every cable cross closes and every spring
is within [l0, l0 + delta] (so springs and cables are in tension). The stages are independent,
so the admissible set is the product of the stages' and ``sample_admissible`` draws each
stage's part on its own. Numpy only.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.model.crosses import (
    bar_cross_side,
    cable_cross_spring,
    cable_cross_spring_squared,
)
from controllers.model.stack import Stack
from controllers.model.stack_kinematics import as_q

__all__ = [
    "StackTensions",
    "admissibility",
    "is_admissible",
    "potential_energy",
    "potential_energy_gradient",
    "reference_q",
    "sample_admissible",
    "sides",
    "spring_lengths",
    "spring_ranges",
    "tensions",
]


def sides(q: np.ndarray, stack: Stack) -> list[np.ndarray]:
    """Each cross's side: s (Eq. 1) for bars, a (Eq. 2) for cables [m] (NaN where a cable
    cross cannot close), each shape () or (n,)."""
    q = as_q(q, stack)
    out = []
    with np.errstate(invalid="ignore"):
        for k, s in enumerate(stack.stages):
            r1, r2 = q[..., 2 * k], q[..., 2 * k + 1]
            out.append(cable_cross_spring(r1, r2, s.L, np.sqrt) if s.is_cables
                       else bar_cross_side(r1, r2, np.sqrt))  # fmt: skip
    return out


def spring_lengths(q: np.ndarray, stack: Stack) -> np.ndarray:
    """Equilibrium lengths of the equivalent springs [m], order of ``Stack.spring_names``
    (bars: bottom, top, left, right, all s; cables: bottom, top, both a), (S,) or (n, S)."""
    cols = []
    for s, side in zip(stack.stages, sides(q, stack), strict=True):
        cols += [side] * (2 if s.is_cables else 4)
    return np.stack(cols, axis=-1)


def spring_ranges(stack: Stack) -> np.ndarray:
    """Admissible [min, max] length of each spring [m], shape (S, 2), order of
    ``spring_lengths``."""
    rows = []
    for s in stack.stages:
        rows += [(s.l0, s.l0 + s.delta)] * (2 if s.is_cables else 4)
    return np.array(rows)


class StackTensions(NamedTuple):
    """Axial forces at equilibrium [N], tension positive (bars in compression: negative).

    Attributes:
        springs: The equivalent springs, order of ``Stack.spring_names``.
        actuators: The 2N actuators bottom-up: a bar's force (negative) or a cable's pull.
        fixed_bars: The fixed bars of the cable crosses, two per cable stage, bottom-up.
    """

    springs: np.ndarray
    actuators: np.ndarray
    fixed_bars: np.ndarray


def tensions(q: np.ndarray, stack: Stack) -> StackTensions:
    """Tensions in every spring, actuator and fixed bar at the equilibrium of q [N].

    Bar cross: T = K (s - l0) in the four springs, -T rho_i / s in bar i. Cable cross:
    T_c = K (a - l0) in the two springs, T_c rho_2 / a in cable 1, T_c rho_1 / a in cable 2,
    -T_c L / a in each fixed bar (``controllers.model.statics.tensions``, stage by stage).

    Args:
        q: Actuator lengths [m], shape (2N,) or (n, 2N).
        stack: The stack.
    """
    q = as_q(q, stack)
    springs, act, fixed = [], [], []
    for k, (s, side) in enumerate(zip(stack.stages, sides(q, stack), strict=True)):
        r1, r2 = q[..., 2 * k], q[..., 2 * k + 1]
        T = s.K * (side - s.l0)
        if s.is_cables:
            springs += [T, T]
            act += [T * r2 / side, T * r1 / side]
            fixed += [-T * s.L / side, -T * s.L / side]
        else:
            springs += [T] * 4
            act += [-T * r1 / side, -T * r2 / side]
    empty = np.zeros((*q.shape[:-1], 0))
    return StackTensions(np.stack(springs, axis=-1), np.stack(act, axis=-1),
                         np.stack(fixed, axis=-1) if fixed else empty)  # fmt: skip


def potential_energy(q: np.ndarray, stack: Stack) -> float | np.ndarray:
    """The springs' energy at the equilibrium of q [J]: sum over the crosses of
    2K (s - l0)^2 (bars, Eq. 4's U1) or K (a - l0)^2 (cables, U2)."""
    u = 0.0
    for s, side in zip(stack.stages, sides(q, stack), strict=True):
        u = u + (1.0 if s.is_cables else 2.0) * s.K * (side - s.l0) ** 2
    return u


def potential_energy_gradient(q: np.ndarray, stack: Stack) -> np.ndarray:
    """dU/dq [N], shape (2N,) or (n, 2N): minus each actuator's axial force (virtual work).

    Bars: dU/drho_i = K (s - l0) rho_i / s; cables: dU/drho_1 = -K (a - l0) rho_2 / a.
    """
    return -tensions(q, stack).actuators


def reference_q(stack: Stack) -> np.ndarray:
    """The configuration the plant is assembled in [m], shape (2N,): per stage the centre of
    its stroke box where admissible (the paper's), else the symmetric configuration rho_1 =
    rho_2 nearest to it whose springs are mid-range. Symmetric configurations do not turn a
    cable cross's top, so every rail starts horizontal."""
    out = []
    for k, s in enumerate(stack.stages):
        c = 0.5 * (s.rho_min + s.rho_max)
        if not _stage_ok(stack, k, np.array([c]), np.array([c]), 0.0)[0]:
            mid = s.l0 + 0.5 * s.delta  # a spring length mid-range: Eq. 1 or Eq. 2 inverted
            r = float(np.sqrt(s.L**2 - mid**2)) if s.is_cables else float(np.sqrt(2.0) * mid)
            c = min(max(r, s.rho_min), s.rho_max)
        out += [c, c]
    return np.array(out)


def _closes(r1, r2, L):
    """Whether a cable cross closes: a^2 = L^2 - rho_1 rho_2 > 0 and |rho_1 - rho_2| < 2a."""
    a2 = cable_cross_spring_squared(r1, r2, L)
    with np.errstate(invalid="ignore"):
        return (a2 > 0.0) & (np.abs(r1 - r2) < 2.0 * np.sqrt(np.maximum(a2, 0.0)))


def admissibility(q: np.ndarray, stack: Stack, tol: float = 0.0) -> list[str]:
    """Every violated condition of one configuration, naming the stage and actuator or
    spring (empty when admissible): strokes, cable crosses that cannot close, spring ranges.

    Args:
        q: Actuator lengths [m], shape (2N,).
        stack: The stack.
        tol: Slack allowed on every bound [m].
    """
    q = as_q(q, stack)
    if q.ndim != 1:
        raise ValueError("admissibility() takes one configuration")
    out = []
    for name, v, lo, hi in zip(stack.actuator_names, q, stack.q_min, stack.q_max, strict=True):
        if not lo - tol <= v <= hi + tol:
            out.append(f"{name} = {v * 1e3:.3f} mm outside its stroke [{lo * 1e3:g}, "
                       f"{hi * 1e3:g}] mm")  # fmt: skip
    for k, s in enumerate(stack.stages):
        if s.is_cables and not _closes(q[2 * k], q[2 * k + 1], s.L):
            out.append(f"stage {k + 1}: the cable cross cannot close (needs rho_1 rho_2 < L^2 "
                       "and |rho_1 - rho_2| < 2a)")  # fmt: skip
    if out and any("cannot close" in m for m in out):
        return out
    ell, rng = spring_lengths(q, stack), spring_ranges(stack)
    for name, v, (lo, hi) in zip(stack.spring_names, ell, rng, strict=True):
        if not lo - tol <= v <= hi + tol:
            out.append(f"spring {name} = {v * 1e3:.3f} mm outside [{lo * 1e3:g}, "
                       f"{hi * 1e3:g}] mm")  # fmt: skip
    return out


def _stage_ok(stack: Stack, k: int, r1, r2, tol: float):
    """Admissibility of stage k's part of a batch, shape (n,)."""
    s = stack.stages[k]
    ok = (r1 >= s.rho_min - tol) & (r1 <= s.rho_max + tol)
    ok &= (r2 >= s.rho_min - tol) & (r2 <= s.rho_max + tol)
    with np.errstate(invalid="ignore"):
        if s.is_cables:
            ok &= _closes(r1, r2, s.L)
            side = cable_cross_spring(r1, r2, s.L, np.sqrt)
        else:
            side = bar_cross_side(r1, r2, np.sqrt)
        ok &= (side >= s.l0 - tol) & (side <= s.l0 + s.delta + tol)
    return ok


def is_admissible(q: np.ndarray, stack: Stack, tol: float = 0.0) -> bool | np.ndarray:
    """Whether q respects the strokes, the spring ranges and closed cable crosses.

    Args:
        q: Actuator lengths [m], shape (2N,) or (n, 2N).
        stack: The stack.
        tol: Slack allowed on every bound [m].

    Returns:
        A bool, or a bool array of shape (n,).
    """
    q = as_q(q, stack)
    qq = np.atleast_2d(q)
    ok = np.ones(len(qq), dtype=bool)
    for k in range(stack.n_stages):
        ok &= _stage_ok(stack, k, qq[:, 2 * k], qq[:, 2 * k + 1], tol)
    return bool(ok[0]) if q.ndim == 1 else ok


def sample_admissible(
    stack: Stack, n: int, rng: np.random.Generator, margin: float = 0.0
) -> np.ndarray:
    """n configurations uniform over the admissible set (rejection sampling, stage by stage:
    the set is the product of the stages').

    Args:
        stack: The stack.
        n: Number of configurations.
        rng: Seeded generator.
        margin: Distance kept from every bound [m].

    Returns:
        Actuator lengths [m], shape (n, 2N).
    """
    out = np.empty((n, stack.n_actuators))
    for k, s in enumerate(stack.stages):
        got: list[np.ndarray] = []
        count = 0
        lo, hi = s.rho_min + margin, s.rho_max - margin
        while count < n:
            r = rng.uniform(lo, hi, size=(4 * n + 16, 2))
            r = r[_stage_ok(stack, k, r[:, 0], r[:, 1], -margin)]
            got.append(r)
            count += len(r)
            if count == 0 and len(got) > 50:
                raise ValueError(f"stage {k + 1}: no admissible configuration found with a "
                                 f"margin of {margin} m")  # fmt: skip
        out[:, 2 * k : 2 * k + 2] = np.concatenate(got)[:n]
    return out

"""Closed-form linear algebra of a full-row-rank 3x4 Jacobian (Section 3, Eqs. 13-14).

* ``pinv_3x4(J, damping)``: J^+ = J^T (J J^T + lambda^2 I)^-1 with the 3x3 symmetric inverse by
  cofactors (lambda = 0: Moore-Penrose; lambda > 0: damped least squares). ``null_vector(J)``:
  the unit vector n spanning ker J, from the signed 3x3 minors (generalised cross product),
  so that I - J^+ J = n n^T.
* ``pinv_apply_terms(j, v0, v1, v2, lam2)`` and ``null_terms(j)``: the kernels every law calls
  once per control tick, on the flat row-major 12 entries of J (a few microseconds on Python
  floats, about 10x faster than numpy on 3x4 matrices). The equations are written once and
  evaluated on floats (one J) or on arrays (a batch).

Numpy only; below every law (the laws import it, never the other way round).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from controllers.model import checks

__all__ = [
    "null_terms",
    "null_vector",
    "pinv_3x4",
    "pinv_apply_terms",
    "symmetric_inverse_3x3",
]

_sqrt = math.sqrt


def _gram_inverse(j, lam2):
    """(J J^T + lam2 I)^-1 by cofactors: its 6 distinct entries i00, i01, i02, i11, i12, i22."""
    j00, j01, j02, j03, j10, j11, j12, j13, j20, j21, j22, j23 = j
    a = j00 * j00 + j01 * j01 + j02 * j02 + j03 * j03 + lam2
    b = j00 * j10 + j01 * j11 + j02 * j12 + j03 * j13
    c = j00 * j20 + j01 * j21 + j02 * j22 + j03 * j23
    d = j10 * j10 + j11 * j11 + j12 * j12 + j13 * j13 + lam2
    e = j10 * j20 + j11 * j21 + j12 * j22 + j13 * j23
    f = j20 * j20 + j21 * j21 + j22 * j22 + j23 * j23 + lam2
    return symmetric_inverse_3x3(a, b, c, d, e, f)


def symmetric_inverse_3x3(a, b, c, d, e, f):
    """The inverse of the symmetric [[a, b, c], [b, d, e], [c, e, f]] by cofactors: its 6
    distinct entries i00, i01, i02, i11, i12, i22 (ZeroDivisionError where it is singular).

    The Gram matrix J J^T of any 3 x n Jacobian (the paper's 3 x 4, a stack's 3 x 2N).
    """
    c00 = d * f - e * e
    c01 = c * e - b * f
    c02 = b * e - c * d
    c11 = a * f - c * c
    c12 = b * c - a * e
    c22 = a * d - b * b
    r = 1.0 / (a * c00 + b * c01 + c * c02)
    return c00 * r, c01 * r, c02 * r, c11 * r, c12 * r, c22 * r


def _pinv_terms(j, lam2):
    """J^T (J J^T + lam2 I)^-1, 4x3 row-major (12 entries)."""
    i00, i01, i02, i11, i12, i22 = _gram_inverse(j, lam2)
    j00, j01, j02, j03, j10, j11, j12, j13, j20, j21, j22, j23 = j
    out = []
    for r0, r1, r2 in ((j00, j10, j20), (j01, j11, j21), (j02, j12, j22), (j03, j13, j23)):
        out += [
            r0 * i00 + r1 * i01 + r2 * i02,
            r0 * i01 + r1 * i11 + r2 * i12,
            r0 * i02 + r1 * i12 + r2 * i22,
        ]
    return out


def pinv_apply_terms(j: Sequence[Any], v0: Any, v1: Any, v2: Any, lam2: float) -> list[Any]:
    """J^T (J J^T + lam2 I)^-1 v for v = (v0, v1, v2): 4 entries (floats or arrays).

    Args:
        j: The 12 row-major entries of J.
        v0: First entry of v (e.g. the task velocity [m/s]); v1, v2 likewise.
        v1: Second entry of v.
        v2: Third entry of v ([rad/s] for the task velocity).
        lam2: lambda^2, the squared DLS factor [-].
    """
    i00, i01, i02, i11, i12, i22 = _gram_inverse(j, lam2)
    j00, j01, j02, j03, j10, j11, j12, j13, j20, j21, j22, j23 = j
    w0 = i00 * v0 + i01 * v1 + i02 * v2
    w1 = i01 * v0 + i11 * v1 + i12 * v2
    w2 = i02 * v0 + i12 * v1 + i22 * v2
    return [
        j00 * w0 + j10 * w1 + j20 * w2,
        j01 * w0 + j11 * w1 + j21 * w2,
        j02 * w0 + j12 * w1 + j22 * w2,
        j03 * w0 + j13 * w1 + j23 * w2,
    ]


def null_terms(j: Sequence[Any], sqrt: Callable[[Any], Any] = _sqrt) -> tuple[Any, ...]:
    """Unit generalised cross product of the rows of J: n_i = (-1)^(i+1) M_i / |M|, 4 entries.

    M_i is the 3x3 minor of J without column i; det([J; n^T]) = |M| > 0 fixes the sign.

    Args:
        j: The 12 row-major entries of J (floats, or arrays of a batch with ``np.sqrt``).
        sqrt: The square root for the entries' type.
    """
    j00, j01, j02, j03, j10, j11, j12, j13, j20, j21, j22, j23 = j
    m01 = j10 * j21 - j11 * j20  # 2x2 minors of rows 1, 2
    m02 = j10 * j22 - j12 * j20
    m03 = j10 * j23 - j13 * j20
    m12 = j11 * j22 - j12 * j21
    m13 = j11 * j23 - j13 * j21
    m23 = j12 * j23 - j13 * j22
    n0 = -(j01 * m23 - j02 * m13 + j03 * m12)
    n1 = j00 * m23 - j02 * m03 + j03 * m02
    n2 = -(j00 * m13 - j01 * m03 + j03 * m01)
    n3 = j00 * m12 - j01 * m02 + j02 * m01
    r = 1.0 / sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
    return n0 * r, n1 * r, n2 * r, n3 * r


def _as_j(J: np.ndarray) -> np.ndarray:
    J = np.asarray(J, dtype=float)
    if J.shape[-2:] != (3, 4) or J.ndim > 3:
        raise ValueError(f"J must have shape (3, 4) or (n, 3, 4), got {J.shape}")
    return J


def _entries(J: np.ndarray) -> tuple[np.ndarray, ...]:
    """The 12 entries of a batch (n, 3, 4), row-major, each of shape (n,)."""
    return tuple(J[..., r, c] for r in range(3) for c in range(4))


def pinv_3x4(J: np.ndarray, damping: float = 0.0) -> np.ndarray:
    """Closed-form (damped) pseudo-inverse of full-row-rank 3x4 matrices.

    J^+ = J^T (J J^T + lambda^2 I)^-1 with the 3x3 symmetric inverse by cofactors (no SVD).
    With lambda = 0 this is the Moore-Penrose pseudo-inverse (rank(J) = 3 required); with
    lambda > 0 it is the damped-least-squares inverse, defined for any J.

    Args:
        J: Shape (3, 4) or a batch (n, 3, 4); for the kinematic Jacobian [m/m] and [rad/m].
        damping: lambda, in the units of J's entries (SI: a number) [-].

    Returns:
        Shape (4, 3) or (n, 4, 3).

    Raises:
        ValueError: wrong shape, or (for one matrix, lambda = 0) J J^T singular.
    """
    lam2 = checks.nonnegative(damping, "damping") ** 2
    J = _as_j(J)
    if J.ndim == 2:  # one matrix: the float path is faster than numpy on 0-d arrays
        try:
            out = np.array(_pinv_terms(J.ravel().tolist(), lam2)).reshape(4, 3)
        except ZeroDivisionError:
            out = np.full((4, 3), np.nan)
        if not np.all(np.isfinite(out)):
            raise ValueError("J J^T is singular (rank(J) < 3): use damping > 0")
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        t = _pinv_terms(_entries(J), lam2)
    return np.stack(t, axis=-1).reshape((*J.shape[:-2], 4, 3))


def null_vector(J: np.ndarray) -> np.ndarray:
    """Unit vector spanning ker J of a full-row-rank 3x4 J (generalised cross product).

    n_i = (-1)^(i+1) M_i / |M| with M_i the minor of J without column i, so that J n = 0,
    |n| = 1, det([J; n^T]) > 0 and I - J^+ J = n n^T (J^+ the Moore-Penrose inverse).

    Args:
        J: Shape (3, 4) or (n, 3, 4).

    Returns:
        Shape (4,) or (n, 4) [dimensionless].

    Raises:
        ValueError: wrong shape, or (for one matrix) rank(J) < 3 (the null space is not 1-D).
    """
    J = _as_j(J)
    if J.ndim == 2:
        try:
            out = np.array(null_terms(J.ravel().tolist(), _sqrt))
        except ZeroDivisionError:
            out = np.full(4, np.nan)
        if not np.all(np.isfinite(out)):
            raise ValueError("rank(J) < 3: the null space is not one-dimensional")
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        n = null_terms(_entries(J), np.sqrt)
    return np.stack(n, axis=-1)

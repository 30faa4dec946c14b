"""The mechanism's 12 generalised coordinates z: every point, body frame and tendon from them.

The mechanism of ``tensegrity_sim/plant/mjcf.py`` has 16 joints and 2 loop closures, i.e. 12
planar degrees of freedom. Here they are 12 minimal generalised coordinates ``z`` taken from the
analytic geometry (order of ``COORDINATES``):

* the four actuated lengths rho_b1, rho_b2, rho_c1, rho_c2 (held by the position servos);
* the bar cross's free sides q_u1 = (L_A1B1, L_A1A2, L_B1B2) and the cable cross's L_A3B3 =
  q_u2 (Eq. 4's unconstrained coordinates: with the actuated lengths they fix both
  quadrilaterals' shapes; the top sides L_A2B2 and L_A4B4 follow);
* four rail shifts: A1B1's midpoint from O0 along the base rail, O_b from A2B2's midpoint, A3B3's
  midpoint from O_c, and O_m from A4B4's midpoint (the half springs hold them at zero).

Every body's pose follows in closed form (circle intersections as in
``controllers.model.statics``); the positions are complex-analytic in ``z``, so first
derivatives are taken by complex step (``cs_jacobian``, ``pose_jacobian``). The small-motion
model (``controllers.model.dynamics``) and the loaded equilibrium
(``controllers.model.equilibrium``) are both written on these coordinates. Numpy only.
"""

from __future__ import annotations

import numpy as np

from controllers.model.params import Params

__all__ = [
    "COORDINATES",
    "FIXED_TO",
    "N_Z",
    "TENDONS",
    "angle_jacobian",
    "body_frames",
    "centre_of_mass",
    "cs_jacobian",
    "points",
    "pose",
    "pose_jacobian",
    "tendon_lengths",
]

COORDINATES = (
    "rho_b1", "rho_b2", "rho_c1", "rho_c2",
    "L_A1B1", "L_A1A2", "L_B1B2", "L_A3B3",
    "shift_A1B1", "shift_Ob", "shift_A3B3", "shift_Om",
)  # fmt: skip
N_Z = len(COORDINATES)
# Spring tendons as in the MJCF: (name, end, end), the split sides meeting at the rail centres.
TENDONS = (
    ("spring_b_bottom_left", "A1", "O0"),
    ("spring_b_bottom_right", "O0", "B1"),
    ("spring_b_top_left", "A2", "Ob"),
    ("spring_b_top_right", "Ob", "B2"),
    ("spring_c_bottom_left", "A3", "Oc"),
    ("spring_c_bottom_right", "Oc", "B3"),
    ("spring_c_top_left", "A4", "Om"),
    ("spring_c_top_right", "Om", "B4"),
    ("spring_b_left", "A1", "A2"),
    ("spring_b_right", "B1", "B2"),
)
_H_CS = 1e-30  # complex step


def _v(x, y):
    return np.stack(np.broadcast_arrays(x, y), axis=-1)


def _unit(v):
    """v / |v| along the last axis (complex-analytic: no abs)."""
    return v / np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2)[..., None]


def _normal(u):
    """u turned by +90 degrees (counter-clockwise)."""
    return _v(-u[..., 1], u[..., 0])


def points(z: np.ndarray, params: Params) -> dict[str, np.ndarray]:
    """Nodes, rail centres and rail axes for coordinates z, shape (..., 12) -> (..., 2) each.

    Keys: A1..B4, O0, Ob, Oc, Om [m] and the unit rail axes um (intermediate), up (platform).
    """
    rb1, rb2, rc1, rc2, d, e, f, a, xb, eb, xc, ec = (z[..., i] for i in range(N_Z))
    L = params.L
    zero = np.zeros_like(d)
    A1 = _v(xb - d / 2, zero)
    B1 = _v(xb + d / 2, zero)
    xa2 = (d * d + e * e - rb2 * rb2) / (2 * d)  # A2 on circles (A1, e) and (B1, rho_b2)
    A2 = A1 + _v(xa2, np.sqrt(e * e - xa2 * xa2))
    xb2 = (d * d + rb1 * rb1 - f * f) / (2 * d)  # B2 on circles (A1, rho_b1) and (B1, f)
    B2 = A1 + _v(xb2, np.sqrt(rb1 * rb1 - xb2 * xb2))
    um = _unit(B2 - A2)  # the intermediate's rail axis
    nm = _normal(um)
    Ob = 0.5 * (A2 + B2) + eb[..., None] * um
    Oc = Ob + 2 * params.lp * nm
    A3 = Oc + (xc - a / 2)[..., None] * um
    B3 = Oc + (xc + a / 2)[..., None] * um
    xa4 = (a * a + rc1 * rc1 - L * L) / (2 * a)  # A4 on circles (A3, rho_c1) and (B3, L)
    A4 = A3 + xa4[..., None] * um + np.sqrt(rc1 * rc1 - xa4 * xa4)[..., None] * nm
    xb4 = (a * a + L * L - rc2 * rc2) / (2 * a)  # B4 on circles (A3, L) and (B3, rho_c2)
    B4 = A3 + xb4[..., None] * um + np.sqrt(L * L - xb4 * xb4)[..., None] * nm
    up = _unit(B4 - A4)  # the platform's rail axis
    Om = 0.5 * (A4 + B4) + ec[..., None] * up
    O0 = _v(zero, zero)
    return dict(A1=A1, B1=B1, A2=A2, B2=B2, A3=A3, B3=B3, A4=A4, B4=B4,
                O0=O0, Ob=Ob, Oc=Oc, Om=Om, um=um, up=up)  # fmt: skip


# Body -> (anchor point, axis vector from tail to head): the MJCF bodies' frames.
_BODY_FRAMES = {
    "node_a1": ("A1", None),
    "node_b1": ("B1", None),
    "bar_b1_sleeve": ("A1", ("A1", "B2")),
    "bar_b1_rod": ("B2", ("A1", "B2")),
    "bar_b2_sleeve": ("B1", ("B1", "A2")),
    "bar_b2_rod": ("A2", ("B1", "A2")),
    "intermediate": ("Ob", "um"),
    "node_a2": ("A2", "um"),
    "node_a3": ("A3", "um"),
    "node_b3": ("B3", "um"),
    "bar_c1": ("A3", ("A3", "B4")),
    "bar_c2": ("B3", ("B3", "A4")),
    "platform": ("Om", "up"),
    "node_a4": ("A4", "up"),
}
# Bodies fixed to another body's frame: the payload (MassModel.payload > 0) to the platform's.
FIXED_TO = {"payload": "platform"}


def body_frames(z: np.ndarray, params: Params) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every body's anchor point and axis (unit vector along it) for coordinates z.

    Anchors and axes are those of ``controllers.model.inertia.BODY_ANCHORS``; the nodes on the base
    rail keep the world's axes.

    Args:
        z: Generalised coordinates (``COORDINATES``) [m], shape (..., 12); complex allowed.
        params: Robot parameters.

    Returns:
        Body name -> (anchor [m], unit axis), each shape (..., 2).
    """
    pts = points(np.asarray(z), params)
    out = {}
    for name, (anchor, axis) in _BODY_FRAMES.items():
        p = pts[anchor]
        if axis is None:
            u = np.zeros_like(p)
            u[..., 0] = 1.0
        elif isinstance(axis, str):
            u = pts[axis]
        else:
            u = _unit(pts[axis[1]] - pts[axis[0]])
        out[name] = (p, u)
    return out


def tendon_lengths(z: np.ndarray, params: Params) -> np.ndarray:
    """Lengths of the ten spring tendons (``TENDONS``) then cables c1 (A3A4), c2 (B3B4) [m].

    Args:
        z: Generalised coordinates [m], shape (..., 12); complex allowed.
        params: Robot parameters.

    Returns:
        Shape (..., 12).
    """
    pts = points(np.asarray(z), params)
    pairs = [(p, q) for _, p, q in TENDONS] + [("A3", "A4"), ("B3", "B4")]
    out = [pts[q] - pts[p] for p, q in pairs]
    return np.stack([np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2) for v in out], axis=-1)


def centre_of_mass(frames: dict, body: str, com) -> np.ndarray:
    """A body's centre of mass [m], shape (..., 2), from ``body_frames`` and its offset.

    Args:
        frames: ``body_frames`` of some coordinates.
        body: Body name (``controllers.model.inertia.mass_distribution``'s; the payload rides
            on the platform's frame, ``FIXED_TO``).
        com: Offset of the centre of mass along and across the body's axis [m], (2,).
    """
    p, u = frames[FIXED_TO.get(body, body)]
    return p + com[0] * u + com[1] * _normal(u)


def pose(z: np.ndarray, params: Params) -> np.ndarray:
    """Pose [x, y, phi] of O_m ([m], [m], [rad]) for real coordinates z, shape (12,)."""
    pts = points(z, params)
    om, up = pts["Om"], pts["up"]
    return np.array([om[0], om[1], np.arctan2(up[1], up[0])])


# --- derivatives by complex step ------------------------------------------------------------


def cs_jacobian(fun, z0: np.ndarray) -> np.ndarray:
    """d fun / dz at z0 by complex step: fun maps (..., 12) -> (..., k); returns (k, 12)."""
    Z = z0.astype(complex) + 1j * _H_CS * np.eye(N_Z)
    return np.imag(fun(Z)).T / _H_CS


def angle_jacobian(u: np.ndarray, du: np.ndarray) -> np.ndarray:
    """d(angle of u)/dz [rad per unit z] from u (2,) and du/dz (2, 12): u x du / |u|^2."""
    return (u[0] * du[1] - u[1] * du[0]) / (u @ u)


def pose_jacobian(z: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """The pose of O_m and its derivative D = d pose / dz at real coordinates z.

    Args:
        z: Generalised coordinates [m], shape (12,).
        params: Robot parameters.

    Returns:
        (pose [x, y, phi] ([m], [m], [rad]), shape (3,); D [m/m, rad/m], shape (3, 12)).
    """

    def om_up(Z):
        pts = points(Z, params)
        return np.concatenate([pts["Om"], pts["up"]], axis=-1)

    P0 = om_up(z)
    dP = cs_jacobian(om_up, z)  # (4, 12)
    D = np.vstack([dP[:2], angle_jacobian(P0[2:], dP[2:])])
    return np.array([P0[0], P0[1], np.arctan2(P0[3], P0[2])]), D

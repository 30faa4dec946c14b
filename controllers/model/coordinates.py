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
(``controllers.model.equilibrium``) are both written on these coordinates. They are a stack's
coordinates (``controllers.model.stack_coordinates``, stage by stage, the same float
operations) under the paper's names. Numpy only.
"""

from __future__ import annotations

import numpy as np

from controllers.model import stack_coordinates as _sc
from controllers.model.params import Params
from controllers.model.stack_coordinates import angle_jacobian, cs_jacobian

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
# Bodies fixed to another body's frame: the payload (MassModel.payload > 0) to the platform's.
FIXED_TO = {"payload": "platform"}


def points(z: np.ndarray, params: Params) -> dict[str, np.ndarray]:
    """Nodes, rail centres and rail axes for coordinates z, shape (..., 12) -> (..., 2) each.

    Keys: A1..B4, O0, Ob, Oc, Om [m] and the unit rail axes um (intermediate), up (platform).
    """
    b, c = _sc.points(np.asarray(z), params)
    return dict(A1=b["A_bot"], B1=b["B_bot"], A2=b["A_top"], B2=b["B_top"], A3=c["A_bot"],
                B3=c["B_bot"], A4=c["A_top"], B4=c["B_top"], O0=b["O_bot"], Ob=b["O_top"],
                Oc=c["O_bot"], Om=c["O_top"], um=b["u_top"], up=c["u_top"])  # fmt: skip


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
    return _sc.body_frames(np.asarray(z), params)


def tendon_lengths(z: np.ndarray, params: Params) -> np.ndarray:
    """Lengths of the ten spring tendons (``TENDONS``) then cables c1 (A3A4), c2 (B3B4) [m].

    Args:
        z: Generalised coordinates [m], shape (..., 12); complex allowed.
        params: Robot parameters.

    Returns:
        Shape (..., 12).
    """
    return _sc.tendon_lengths(z, params)


def centre_of_mass(frames: dict, body: str, com) -> np.ndarray:
    """A body's centre of mass [m], shape (..., 2), from ``body_frames`` and its offset.

    Args:
        frames: ``body_frames`` of some coordinates.
        body: Body name (``controllers.model.inertia.mass_distribution``'s; the payload rides
            on the platform's frame, ``FIXED_TO``).
        com: Offset of the centre of mass along and across the body's axis [m], (2,).
    """
    p, u = frames[FIXED_TO.get(body, body)]
    return p + com[0] * u + com[1] * np.stack([-u[..., 1], u[..., 0]], axis=-1)


def pose(z: np.ndarray, params: Params) -> np.ndarray:
    """Pose [x, y, phi] of O_m ([m], [m], [rad]) for real coordinates z, shape (12,)."""
    return _sc.pose(z, params)


def pose_jacobian(z: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """The pose of O_m and its derivative D = d pose / dz at real coordinates z.

    Args:
        z: Generalised coordinates [m], shape (12,).
        params: Robot parameters.

    Returns:
        (pose [x, y, phi] ([m], [m], [rad]), shape (3,); D [m/m, rad/m], shape (3, 12)).
    """
    return _sc.pose_jacobian(z, params)

"""Small motions about an equilibrium: an independent, numpy-only model of the plant's dynamics.

The mechanism's planar degrees of freedom are the generalised coordinates ``z`` of
``controllers.model.stack_coordinates`` (the actuated lengths, Eq. 4's free sides, two rail
shifts per cross: the paper's robot has 12, ``controllers.model.coordinates``; a stack of N
crosses 4N + 3 N_bars + N_cables), every body's pose a closed form in z and first derivatives
complex steps. Every function takes the robot: the paper's ``Params`` or any ``Stack``, each
cross with its own springs, dampers and masses. The model is

    M(z0) dz'' + C dz' + K dz = B_u du,

with M = sum over bodies of m J_com^T J_com + I J_angle^T J_angle
(``controllers.model.stack_inertia``, the same table the MJCF is written from), K the Hessian
of the potential (the springs' energy, i.e. Eq. 4's U1 + U2 plus the half springs' 2K shift
terms, and the servos' kp/2 (rho - u)^2),
C = sum of c grad(l) grad(l)^T over the dampers (springs c, half springs 2c, the bars' joint
damping) plus the servos' kv, and B_u = kp on the actuated coordinates. Gravity is not
modelled (off in the paper and in the plant by default). ``linearize`` returns it as the
state-space ``controllers.model.linear.LinearModel``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.errors import InadmissibleError
from controllers.model import checks, kinematics, stack_statics, statics
from controllers.model.coordinates import FIXED_TO, centre_of_mass
from controllers.model.inertia import MassModel
from controllers.model.linear import LinearModel
from controllers.model.stack import Robot, Stack, as_stack
from controllers.model.stack_coordinates import (
    angle_jacobian,
    body_frames,
    cs_jacobian,
    layout,
    pose_jacobian,
    tendon_lengths,
    tendon_table,
)
from controllers.model.stack_inertia import stack_mass_distribution

__all__ = [
    "ServoGains",
    "damping_matrix",
    "eigenvalues",
    "equilibrium",
    "linearize",
    "mass_matrix",
    "match_modes",
    "potential",
    "rest_coordinates",
    "spring_table",
    "stiffness_matrix",
]


@dataclass(frozen=True)
class ServoGains:
    """Gains of the four position servos: force = kp (u - rho) - kv rho_dot (MuJoCo 'position').

    The MJCF generator's ``ModelOptions`` takes its defaults from here.

    Attributes:
        kp_bar: Stiffness of the bar servos [N/m].
        kp_cable: Stiffness of the cable servos [N/m].
        kv_bar: Velocity gain of the bar servos [N s/m].
        kv_cable: Velocity gain of the cable servos [N s/m].
    """

    kp_bar: float = 1e5
    kp_cable: float = 1e5
    kv_bar: float = 200.0
    kv_cable: float = 200.0

    def __post_init__(self) -> None:
        for k, unit in (("kp_bar", "N/m"), ("kp_cable", "N/m"), ("kv_bar", "N s/m"),
                        ("kv_cable", "N s/m")):  # fmt: skip
            object.__setattr__(self, k, checks.nonnegative(getattr(self, k), f"ServoGains.{k}",
                                                           unit=unit))  # fmt: skip

    @property
    def kp(self) -> np.ndarray:
        """kp of ``[b1, b2, c1, c2]`` [N/m], shape (4,) (the paper's robot)."""
        return np.array([self.kp_bar, self.kp_bar, self.kp_cable, self.kp_cable])

    @property
    def kv(self) -> np.ndarray:
        """kv of ``[b1, b2, c1, c2]`` [N s/m], shape (4,) (the paper's robot)."""
        return np.array([self.kv_bar, self.kv_bar, self.kv_cable, self.kv_cable])

    def kp_of(self, robot: Robot) -> np.ndarray:
        """kp of the robot's 2N actuators, bottom-up [N/m]."""
        return np.array([self.kp_cable if s.is_cables else self.kp_bar
                         for s in as_stack(robot).stages for _ in (1, 2)])  # fmt: skip

    def kv_of(self, robot: Robot) -> np.ndarray:
        """kv of the robot's 2N actuators, bottom-up [N s/m]."""
        return np.array([self.kv_cable if s.is_cables else self.kv_bar
                         for s in as_stack(robot).stages for _ in (1, 2)])  # fmt: skip


def equilibrium(q: np.ndarray, params: Robot, gains: ServoGains | None = None):
    """The analytic equilibrium of q: coordinates z0 and the servo set-points u0 holding it.

    z0 = [q, s, s, s, a, 0, 0, 0, 0] for the paper's robot (Eqs. 1-2: a rhombus of side s and
    an isosceles trapezoid of legs a, every rail shift zero; a stack: each cross's sides, then
    its zero shifts); u0 = q + grad_q U / kp: each servo deflects by the static load it
    carries, as ``Plant.preloaded_command`` commands.

    Args:
        q: Actuator lengths [m], shape (2N,).
        params: The robot (``Params`` or ``Stack``).
        gains: Servo gains (``ServoGains()`` by default).

    Returns:
        (z0 [m] shape (n_z,), u0 [m] shape (2N,)).

    Raises:
        InadmissibleError: if q violates a joint limit, spring range or taut-cable condition.
    """
    g = gains or ServoGains()
    q = np.asarray(q, dtype=float)
    stack = isinstance(params, Stack)
    problems = (stack_statics.admissibility(q, params) if stack
                else kinematics.admissibility(q, params))  # fmt: skip
    if problems:
        raise InadmissibleError("dynamics.equilibrium(q): " + "; ".join(problems))
    z0 = rest_coordinates(q, params)
    if not stack:
        return z0, q + statics.potential_energy_gradient(q, params) / g.kp
    return z0, q + stack_statics.potential_energy_gradient(q, params) / g.kp_of(params)


def rest_coordinates(q: np.ndarray, params: Robot) -> np.ndarray:
    """The coordinates z0 [m], shape (n_z,), of the gravity-free equilibrium of q (Eqs. 1-2:
    each cross's free sides s or a, every rail shift zero); q is not checked."""
    q = np.asarray(q, dtype=float)
    if not isinstance(params, Stack):
        qu1, qu2 = statics.analytic_unconstrained(q, params)
        return np.concatenate([q, qu1, qu2, np.zeros(4)])
    sides = stack_statics.sides(q, params)
    free = [v for st, a in zip(params.stages, sides, strict=True)
            for v in ([a] if st.is_cables else [a, a, a])]  # fmt: skip
    return np.concatenate([q, free, np.zeros(2 * params.n_stages)])


def mass_matrix(z: np.ndarray, params: Robot, mass: MassModel | None = None) -> np.ndarray:
    """Mass matrix M(z) = sum_b m_b J_b^T J_b + I_b w_b^T w_b [kg, kg m, kg m^2], (n_z, n_z).

    J_b = d(centre of mass of b)/dz and w_b = d(angle of b)/dz (complex step), with the masses,
    centres of mass and in-plane inertias of ``stack_inertia.stack_mass_distribution``.

    Args:
        z: Generalised coordinates [m], shape (n_z,).
        params: The robot.
        mass: Mass figures beyond the robot's own (``MassModel()`` by default).
    """
    z = np.asarray(z, dtype=float)
    bodies = stack_mass_distribution(params, mass)
    names = list(bodies)

    def frames(Z):
        fr = body_frames(Z, params)
        cols = []
        for n in names:
            cols += [centre_of_mass(fr, n, bodies[n].com), fr[FIXED_TO.get(n, n)][1]]
        return np.concatenate(cols, axis=-1)

    F0 = frames(z)
    dF = cs_jacobian(frames, z)
    M = np.zeros((len(z), len(z)))
    for i, n in enumerate(names):
        b = bodies[n]
        J = dF[4 * i : 4 * i + 2]
        w = angle_jacobian(F0[4 * i + 2 : 4 * i + 4], dF[4 * i + 2 : 4 * i + 4])
        M += b.mass * J.T @ J + b.inertia[1] * np.outer(w, w)
    return 0.5 * (M + M.T)


def spring_table(params: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stiffness [N/m], free length [m] and damping [N s/m] of the spring tendons (the paper:
    the ten of ``coordinates.TENDONS``): ``stack_coordinates.tendon_table``."""
    return tendon_table(params)


def _kp(params: Robot, g: ServoGains) -> np.ndarray:
    return g.kp_of(params) if isinstance(params, Stack) else g.kp


def _kv(params: Robot, g: ServoGains) -> np.ndarray:
    return g.kv_of(params) if isinstance(params, Stack) else g.kv


def potential(
    z: np.ndarray, u: np.ndarray, params: Robot, gains: ServoGains | None = None
) -> np.ndarray:
    """Potential energy [J]: the spring tendons' plus the servos' kp/2 (rho - u)^2.

    The springs' part equals Eq. 4's U1(q1, q_u1) + U2(q2, q_u2) plus 2K times the square of
    each rail shift (the half springs), which ``tests/test_dynamics.py`` checks.

    Args:
        z: Generalised coordinates [m], shape (..., n_z); complex allowed.
        u: Servo set-points [m], shape (2N,) (or (..., 2N), one per z).
        params: The robot.
        gains: Servo gains.
    """
    g = gains or ServoGains()
    z = np.asarray(z)
    k, l0, _ = spring_table(params)
    ell = tendon_lengths(z, params)[..., : len(k)]
    springs = 0.5 * np.sum(k * (ell - l0) ** 2, axis=-1)
    u = np.asarray(u)
    nu = u.shape[-1]
    servos = 0.5 * np.sum(_kp(params, g) * (z[..., :nu] - u) ** 2, axis=-1)
    return springs + servos


def _gradient(z: np.ndarray, u: np.ndarray, params: Robot, gains: ServoGains) -> np.ndarray:
    """dV/dz [N] by complex step, shape (n_z,)."""
    return cs_jacobian(lambda Z: potential(Z, u, params, gains), np.asarray(z, dtype=float))


def stiffness_matrix(
    z: np.ndarray, u: np.ndarray, params: Robot, gains: ServoGains | None = None
) -> np.ndarray:
    """K = d2V/dz2 [N/m, N, N m] (central differences of the complex-step gradient), (n_z, n_z).

    At an equilibrium this is the whole linear stiffness: the springs' elastic part
    k grad(l) grad(l)^T, their pre-stress part T d2l/dz2, and kp on the actuated coordinates.

    Args:
        z: Generalised coordinates [m], shape (n_z,).
        u: Servo set-points [m], shape (2N,).
        params: The robot.
        gains: Servo gains.
    """
    g = gains or ServoGains()
    z = np.asarray(z, dtype=float)
    n, h = len(z), 1e-6
    H = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        H[:, j] = (_gradient(z + e, u, params, g) - _gradient(z - e, u, params, g)) / (2 * h)
    return 0.5 * (H + H.T)


def damping_matrix(z: np.ndarray, params: Robot, gains: ServoGains | None = None) -> np.ndarray:
    """C = sum_i c_i grad(l_i) grad(l_i)^T [N s/m...], shape (n_z, n_z), symmetric PSD.

    Dampers: each spring tendon (c = the cross's damping, the half springs 2c), the bars'
    prismatic joints (the cross's damping) and the servos' kv on the actuated lengths.

    Args:
        z: Generalised coordinates [m], shape (n_z,).
        params: The robot.
        gains: Servo gains.
    """
    g = gains or ServoGains()
    z = np.asarray(z, dtype=float)
    _, _, cd = spring_table(params)
    G = cs_jacobian(lambda Z: tendon_lengths(Z, params), z)  # (lengths, coordinates)
    C = G[: len(cd)].T @ (cd[:, None] * G[: len(cd)])
    # The actuated lengths come first: the servos' kv, and the bar joints' damping.
    stages = as_stack(params).stages
    joint = np.array([0.0 if s.is_cables else s.damping for s in stages for _ in (1, 2)])
    n = len(joint)
    C[:n, :n] += np.diag(_kv(params, g) + joint)
    return 0.5 * (C + C.T)


def linearize(
    q: np.ndarray,
    params: Robot,
    mass: MassModel | None = None,
    gains: ServoGains | None = None,
) -> LinearModel:
    """Linear state-space model of the plant at rest at the analytic equilibrium of q.

    M dz'' + C dz' + K dz = B_u du with M, K, C from ``mass_matrix``, ``stiffness_matrix``,
    ``damping_matrix`` at z0, and B_u = kp on the actuated coordinates.

    Args:
        q: Actuator lengths [m], shape (2N,) (admissible, cables taut).
        params: The robot (``Params`` or ``Stack``).
        mass: Mass figures beyond the robot's own.
        gains: Servo gains.
    """
    g = gains or ServoGains()
    z0, u0 = equilibrium(q, params, g)
    M = mass_matrix(z0, params, mass)
    K = stiffness_matrix(z0, u0, params, g)
    Cd = damping_matrix(z0, params, g)
    nz, nu = layout(params).n_z, len(u0)
    kp = _kp(params, g)
    Bf = np.zeros((nz, nu))
    Bf[:nu] = np.diag(kp)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((nz, nz)), np.eye(nz)], [-Minv @ K, -Minv @ Cd]])
    B = np.vstack([np.zeros((nz, nu)), Minv @ Bf])

    pose0, D = pose_jacobian(z0, params)
    C = np.zeros((3, 2 * nz))
    C[:, :nz] = D
    return LinearModel(A, B, C, np.zeros((3, nu)), M, K, Cd, Bf, z0, u0, pose0, kp,
                       _kv(params, g))  # fmt: skip


def eigenvalues(
    q: np.ndarray,
    params: Robot,
    mass: MassModel | None = None,
    gains: ServoGains | None = None,
) -> np.ndarray:
    """Continuous eigenvalues s [1/s] of the linearised plant at q, shape (2 n_z,), by |s|.

    Args:
        q: Actuator lengths [m], shape (2N,).
        params: The robot.
        mass: Mass figures beyond the robot's own.
        gains: Servo gains.
    """
    return linearize(q, params, mass, gains).eigenvalues()


def match_modes(reference: np.ndarray, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Match every reference eigenvalue to a distinct candidate, greedily by relative error.

    Pairs are taken in increasing order of |s_c - s_r| / |s_r| (a greedy assignment; for
    well-separated spectra it is the optimal one).

    Args:
        reference: Eigenvalues to match [1/s], shape (n,).
        candidates: Eigenvalues to choose from [1/s], shape (m,), m >= n.

    Returns:
        (index into candidates for each reference eigenvalue, relative errors), shape (n,) each.
    """
    r = np.asarray(reference, dtype=complex)
    c = np.asarray(candidates, dtype=complex)
    if len(c) < len(r):
        raise ValueError(f"{len(r)} eigenvalues to match but only {len(c)} candidates")
    cost = np.abs(c[None, :] - r[:, None]) / np.abs(r)[:, None]
    idx = np.full(len(r), -1)
    err = np.zeros(len(r))
    free_r = np.ones(len(r), bool)
    free_c = np.ones(len(c), bool)
    for flat in np.argsort(cost, axis=None, kind="stable"):
        i, j = divmod(int(flat), len(c))
        if free_r[i] and free_c[j]:
            idx[i], err[i] = j, cost[i, j]
            free_r[i] = free_c[j] = False
            if not free_r.any():
                break
    return idx, err

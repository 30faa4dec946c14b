"""Small motions about an equilibrium: an independent, numpy-only model of the plant's dynamics.

The mechanism's 12 planar degrees of freedom are the generalised coordinates ``z`` of
``controllers.model.coordinates`` (the actuated lengths, Eq. 4's free sides, four rail shifts),
every body's pose a closed form in z and first derivatives complex steps. The model is

    M(z0) dz'' + C dz' + K dz = B_u du,

with M = sum over bodies of m J_com^T J_com + I J_angle^T J_angle (``controllers.model.inertia``,
the same table the MJCF is written from), K the Hessian of the potential (the springs' energy,
i.e. Eq. 4's U1 + U2 plus the half springs' 2K shift terms, and the servos' kp/2 (rho - u)^2),
C = sum of c grad(l) grad(l)^T over the dampers (springs c, half springs 2c, the bars' joint
damping) plus the servos' kv, and B_u = kp on the actuated coordinates. Gravity is not
modelled (off in the paper and in the plant by default). ``linearize`` returns it as the
state-space ``controllers.model.linear.LinearModel``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.errors import InadmissibleError
from controllers.model import checks, kinematics, statics
from controllers.model.coordinates import (
    FIXED_TO,
    N_Z,
    TENDONS,
    angle_jacobian,
    body_frames,
    centre_of_mass,
    cs_jacobian,
    pose_jacobian,
    tendon_lengths,
)
from controllers.model.inertia import MassModel, mass_distribution
from controllers.model.linear import LinearModel
from controllers.model.params import Params

__all__ = [
    "ServoGains",
    "damping_matrix",
    "eigenvalues",
    "equilibrium",
    "linearize",
    "mass_matrix",
    "match_modes",
    "potential",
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
        """kp of ``[b1, b2, c1, c2]`` [N/m], shape (4,)."""
        return np.array([self.kp_bar, self.kp_bar, self.kp_cable, self.kp_cable])

    @property
    def kv(self) -> np.ndarray:
        """kv of ``[b1, b2, c1, c2]`` [N s/m], shape (4,)."""
        return np.array([self.kv_bar, self.kv_bar, self.kv_cable, self.kv_cable])


def equilibrium(q: np.ndarray, params: Params, gains: ServoGains | None = None):
    """The analytic equilibrium of q: coordinates z0 and the servo set-points u0 holding it.

    z0 = [q, s, s, s, a, 0, 0, 0, 0] (Eqs. 1-2: a rhombus of side s and an isosceles trapezoid
    of legs a, every rail shift zero); u0 = q + grad_q(U1 + U2) / kp: each servo deflects by
    the static load it carries, as ``Plant.preloaded_command`` commands.

    Args:
        q: Actuator lengths [m], shape (4,).
        params: Robot parameters.
        gains: Servo gains (``ServoGains()`` by default).

    Returns:
        (z0 [m] shape (12,), u0 [m] shape (4,)).

    Raises:
        InadmissibleError: if q violates a joint limit, spring range or taut-cable condition.
    """
    g = gains or ServoGains()
    q = np.asarray(q, dtype=float)
    problems = kinematics.admissibility(q, params)
    if problems:
        raise InadmissibleError("dynamics.equilibrium(q): " + "; ".join(problems))
    qu1, qu2 = statics.analytic_unconstrained(q, params)
    z0 = np.concatenate([q, qu1, qu2, np.zeros(4)])
    u0 = q + statics.potential_energy_gradient(q, params) / g.kp
    return z0, u0


def mass_matrix(z: np.ndarray, params: Params, mass: MassModel | None = None) -> np.ndarray:
    """Mass matrix M(z) = sum_b m_b J_b^T J_b + I_b w_b^T w_b [kg, kg m, kg m^2], (12, 12).

    J_b = d(centre of mass of b)/dz and w_b = d(angle of b)/dz (complex step), with the masses,
    centres of mass and in-plane inertias of ``controllers.model.inertia.mass_distribution``.

    Args:
        z: Generalised coordinates [m], shape (12,).
        params: Robot parameters.
        mass: Mass figures beyond Table 1 (``MassModel()`` by default).
    """
    z = np.asarray(z, dtype=float)
    bodies = mass_distribution(params, mass)
    names = list(bodies)

    def frames(Z):
        fr = body_frames(Z, params)
        cols = []
        for n in names:
            cols += [centre_of_mass(fr, n, bodies[n].com), fr[FIXED_TO.get(n, n)][1]]
        return np.concatenate(cols, axis=-1)

    F0 = frames(z)
    dF = cs_jacobian(frames, z)
    M = np.zeros((N_Z, N_Z))
    for i, n in enumerate(names):
        b = bodies[n]
        J = dF[4 * i : 4 * i + 2]
        w = angle_jacobian(F0[4 * i + 2 : 4 * i + 4], dF[4 * i + 2 : 4 * i + 4])
        M += b.mass * J.T @ J + b.inertia[1] * np.outer(w, w)
    return 0.5 * (M + M.T)


def spring_table(params: Params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stiffness [N/m], free length [m] and damping [N s/m] of the ten spring tendons."""
    K, c = params.K, params.damping
    k, l0, cd = [], [], []
    for name, _, _ in TENDONS:
        half = "_bottom_" in name or "_top_" in name  # a half of a split side: 2K, l0/2, 2c
        free = params.l0b if name.startswith("spring_b") else params.l0c
        k.append(2 * K if half else K)
        l0.append(free / 2 if half else free)
        cd.append(2 * c if half else c)
    return np.array(k), np.array(l0), np.array(cd)


def potential(
    z: np.ndarray, u: np.ndarray, params: Params, gains: ServoGains | None = None
) -> np.ndarray:
    """Potential energy [J]: the spring tendons' plus the servos' kp/2 (rho - u)^2.

    The springs' part equals Eq. 4's U1(q1, q_u1) + U2(q2, q_u2) plus 2K times the square of
    each rail shift (the half springs), which ``tests/test_dynamics.py`` checks.

    Args:
        z: Generalised coordinates [m], shape (..., 12); complex allowed.
        u: Servo set-points [m], shape (4,).
        params: Robot parameters.
        gains: Servo gains.
    """
    g = gains or ServoGains()
    z = np.asarray(z)
    k, l0, _ = spring_table(params)
    ell = tendon_lengths(z, params)[..., : len(TENDONS)]
    springs = 0.5 * np.sum(k * (ell - l0) ** 2, axis=-1)
    servos = 0.5 * np.sum(g.kp * (z[..., :4] - np.asarray(u)) ** 2, axis=-1)
    return springs + servos


def _gradient(z: np.ndarray, u: np.ndarray, params: Params, gains: ServoGains) -> np.ndarray:
    """dV/dz [N] by complex step, shape (12,)."""
    return cs_jacobian(lambda Z: potential(Z, u, params, gains), np.asarray(z, dtype=float))


def stiffness_matrix(
    z: np.ndarray, u: np.ndarray, params: Params, gains: ServoGains | None = None
) -> np.ndarray:
    """K = d2V/dz2 [N/m, N, N m] (central differences of the complex-step gradient), (12, 12).

    At an equilibrium this is the whole linear stiffness: the springs' elastic part
    k grad(l) grad(l)^T, their pre-stress part T d2l/dz2, and kp on the actuated coordinates.

    Args:
        z: Generalised coordinates [m], shape (12,).
        u: Servo set-points [m], shape (4,).
        params: Robot parameters.
        gains: Servo gains.
    """
    g = gains or ServoGains()
    z = np.asarray(z, dtype=float)
    h = 1e-6
    H = np.empty((N_Z, N_Z))
    for j in range(N_Z):
        e = np.zeros(N_Z)
        e[j] = h
        H[:, j] = (_gradient(z + e, u, params, g) - _gradient(z - e, u, params, g)) / (2 * h)
    return 0.5 * (H + H.T)


def damping_matrix(z: np.ndarray, params: Params, gains: ServoGains | None = None) -> np.ndarray:
    """C = sum_i c_i grad(l_i) grad(l_i)^T [N s/m...], shape (12, 12), symmetric PSD.

    Dampers: each spring tendon (c = params.damping, the half springs 2c), the bars' prismatic
    joints (params.damping) and the servos' kv on the four actuated lengths.

    Args:
        z: Generalised coordinates [m], shape (12,).
        params: Robot parameters.
        gains: Servo gains.
    """
    g = gains or ServoGains()
    z = np.asarray(z, dtype=float)
    _, _, cd = spring_table(params)
    G = cs_jacobian(lambda Z: tendon_lengths(Z, params), z)  # (12 lengths, 12 coordinates)
    C = G[: len(TENDONS)].T @ (cd[:, None] * G[: len(TENDONS)])
    # The actuated lengths are coordinates 0-3: the servos' kv, and the bar joints' damping.
    c_act = g.kv + np.array([params.damping, params.damping, 0.0, 0.0])
    C[:4, :4] += np.diag(c_act)
    return 0.5 * (C + C.T)


def linearize(
    q: np.ndarray,
    params: Params,
    mass: MassModel | None = None,
    gains: ServoGains | None = None,
) -> LinearModel:
    """Linear state-space model of the plant at rest at the analytic equilibrium of q.

    M dz'' + C dz' + K dz = B_u du with M, K, C from ``mass_matrix``, ``stiffness_matrix``,
    ``damping_matrix`` at z0, and B_u = kp on the actuated coordinates.

    Args:
        q: Actuator lengths [m], shape (4,) (admissible, cables taut).
        params: Robot parameters.
        mass: Mass figures beyond Table 1.
        gains: Servo gains.
    """
    g = gains or ServoGains()
    z0, u0 = equilibrium(q, params, g)
    M = mass_matrix(z0, params, mass)
    K = stiffness_matrix(z0, u0, params, g)
    Cd = damping_matrix(z0, params, g)
    Bf = np.zeros((N_Z, 4))
    Bf[:4] = np.diag(g.kp)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((N_Z, N_Z)), np.eye(N_Z)], [-Minv @ K, -Minv @ Cd]])
    B = np.vstack([np.zeros((N_Z, 4)), Minv @ Bf])

    pose0, D = pose_jacobian(z0, params)
    C = np.zeros((3, 2 * N_Z))
    C[:, :N_Z] = D
    return LinearModel(A, B, C, np.zeros((3, 4)), M, K, Cd, Bf, z0, u0, pose0, g.kp, g.kv)


def eigenvalues(
    q: np.ndarray,
    params: Params,
    mass: MassModel | None = None,
    gains: ServoGains | None = None,
) -> np.ndarray:
    """Continuous eigenvalues s [1/s] of the linearised plant at q, shape (24,), by |s|.

    Args:
        q: Actuator lengths [m], shape (4,).
        params: Robot parameters.
        mass: Mass figures beyond Table 1.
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

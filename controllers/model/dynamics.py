"""Small motions about an equilibrium: an independent, numpy-only model of the plant's dynamics.

The mechanism of ``tensegrity_sim/plant/mjcf.py`` has 16 joints and 2 loop closures, i.e. 12 planar
degrees of freedom. Here they are 12 minimal generalised coordinates ``z`` taken from the
analytic geometry (order of ``COORDINATES``):

* the four actuated lengths rho_b1, rho_b2, rho_c1, rho_c2 (held by the position servos);
* the bar cross's free sides q_u1 = (L_A1B1, L_A1A2, L_B1B2) and the cable cross's L_A3B3 =
  q_u2 (Eq. 4's unconstrained coordinates: with the actuated lengths they fix both
  quadrilaterals' shapes; the top sides L_A2B2 and L_A4B4 follow);
* four rail shifts: A1B1's midpoint from O0 along the base rail, O_b from A2B2's midpoint, A3B3's
  midpoint from O_c, and O_m from A4B4's midpoint (the half springs hold them at zero).

Every body's pose follows in closed form (circle intersections as in ``controllers.model.statics``);
the positions are complex-analytic in ``z``, so first derivatives are taken by complex step.
The model is

    M(z0) dz'' + C dz' + K dz = B_u du,

with M = sum over bodies of m J_com^T J_com + I J_angle^T J_angle (``controllers.model.inertia``,
the same table the MJCF is written from), K the Hessian of the potential (the springs' energy,
i.e. Eq. 4's U1 + U2 plus the half springs' 2K shift terms, and the servos' kp/2 (rho - u)^2),
C = sum of c grad(l) grad(l)^T over the dampers (springs c, half springs 2c, the bars' joint
damping) plus the servos' kv, and B_u = kp on the actuated coordinates. Gravity is not
modelled (off in the paper and in the plant by default).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from controllers.errors import ConfigError, InadmissibleError
from controllers.model import kinematics, statics
from controllers.model.inertia import MassModel, mass_distribution
from controllers.model.params import Params

__all__ = [
    "COORDINATES",
    "FIXED_TO",
    "TENDONS",
    "LinearModel",
    "ServoGains",
    "StepResponse",
    "body_frames",
    "damping_matrix",
    "eigenvalues",
    "equilibrium",
    "linearize",
    "mass_matrix",
    "match_modes",
    "potential",
    "stiffness_matrix",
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
        for k in ("kp_bar", "kp_cable", "kv_bar", "kv_cable"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v >= 0):
                raise ConfigError(f"servo gain {k} = {v!r} is out of range: allowed >= 0")

    @property
    def kp(self) -> np.ndarray:
        """kp of ``[b1, b2, c1, c2]`` [N/m], shape (4,)."""
        return np.array([self.kp_bar, self.kp_bar, self.kp_cable, self.kp_cable])

    @property
    def kv(self) -> np.ndarray:
        """kv of ``[b1, b2, c1, c2]`` [N s/m], shape (4,)."""
        return np.array([self.kv_bar, self.kv_bar, self.kv_cable, self.kv_cable])


# --- geometry: every point and body axis from z ----------------------------------------------


def _v(x, y):
    return np.stack(np.broadcast_arrays(x, y), axis=-1)


def _unit(v):
    """v / |v| along the last axis (complex-analytic: no abs)."""
    return v / np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2)[..., None]


def _normal(u):
    """u turned by +90 degrees (counter-clockwise)."""
    return _v(-u[..., 1], u[..., 0])


def _points(z: np.ndarray, params: Params) -> dict[str, np.ndarray]:
    """Nodes, rail centres and rail axes for coordinates z, shape (..., 12) -> (..., 2) each."""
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
    pts = _points(np.asarray(z), params)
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
    pts = _points(np.asarray(z), params)
    pairs = [(p, q) for _, p, q in TENDONS] + [("A3", "A4"), ("B3", "B4")]
    out = [pts[q] - pts[p] for p, q in pairs]
    return np.stack([np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2) for v in out], axis=-1)


def _pose(z: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """O_m [m] and the platform axis (phi's direction) for z."""
    pts = _points(z, params)
    return pts["Om"], pts["up"]


# --- derivatives ----------------------------------------------------------------------------


def _cs_jacobian(fun, z0: np.ndarray) -> np.ndarray:
    """d fun / dz at z0 by complex step: fun maps (..., 12) -> (..., k); returns (k, 12)."""
    Z = z0.astype(complex) + 1j * _H_CS * np.eye(N_Z)
    return np.imag(fun(Z)).T / _H_CS


def _angle_jacobian(u: np.ndarray, du: np.ndarray) -> np.ndarray:
    """d(angle of u)/dz [rad per unit z] from u (2,) and du/dz (2, 12): u x du / |u|^2."""
    return (u[0] * du[1] - u[1] * du[0]) / (u @ u)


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
            p, u = fr[FIXED_TO.get(n, n)]
            c = bodies[n].com
            cols += [p + c[0] * u + c[1] * _normal(u), u]
        return np.concatenate(cols, axis=-1)

    F0 = frames(z)
    dF = _cs_jacobian(frames, z)
    M = np.zeros((N_Z, N_Z))
    for i, n in enumerate(names):
        b = bodies[n]
        J = dF[4 * i : 4 * i + 2]
        w = _angle_jacobian(F0[4 * i + 2 : 4 * i + 4], dF[4 * i + 2 : 4 * i + 4])
        M += b.mass * J.T @ J + b.inertia[1] * np.outer(w, w)
    return 0.5 * (M + M.T)


def _spring_table(params: Params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    k, l0, _ = _spring_table(params)
    ell = tendon_lengths(z, params)[..., : len(TENDONS)]
    springs = 0.5 * np.sum(k * (ell - l0) ** 2, axis=-1)
    servos = 0.5 * np.sum(g.kp * (z[..., :4] - np.asarray(u)) ** 2, axis=-1)
    return springs + servos


def _gradient(z: np.ndarray, u: np.ndarray, params: Params, gains: ServoGains) -> np.ndarray:
    """dV/dz [N] by complex step, shape (12,)."""
    Z = np.asarray(z, dtype=complex) + 1j * _H_CS * np.eye(N_Z)
    return np.imag(potential(Z, u, params, gains)) / _H_CS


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
    _, _, cd = _spring_table(params)
    G = _cs_jacobian(lambda Z: tendon_lengths(Z, params), z)  # (12 lengths, 12 coordinates)
    C = G[: len(TENDONS)].T @ (cd[:, None] * G[: len(TENDONS)])
    # The actuated lengths are coordinates 0-3: the servos' kv, and the bar joints' damping.
    c_act = g.kv + np.array([params.damping, params.damping, 0.0, 0.0])
    C[:4, :4] += np.diag(c_act)
    return 0.5 * (C + C.T)


class StepResponse(NamedTuple):
    """The linear model's response to a set-point step from rest at t = 0.

    Attributes:
        t: Times [s], shape (n,).
        pose: Pose deviation [x, y, phi] ([m], [m], [rad]), shape (n, 3).
        force: Servo forces ``[b1, b2, c1, c2]`` [N] (MuJoCo's sign: a bar pushing is positive, a
            cable pulling negative), shape (n, 4).
    """

    t: np.ndarray
    pose: np.ndarray
    force: np.ndarray


class LinearModel(NamedTuple):
    """The linearised plant about an equilibrium: dx/dt = A x + B du, pose = C x + D du.

    State x = [dz, dz/dt] (deviations of ``COORDINATES`` and their rates), shape (24,); input
    du = deviation of the set-points [rho_b1, rho_b2, rho_c1, rho_c2] from u0 [m]; output the
    deviation of the pose [x, y, phi] ([m], [m], [rad]) from pose0.

    Attributes:
        A: State matrix [1/s, 1/s^2], shape (24, 24).
        B: Input matrix, shape (24, 4).
        C: Output matrix, shape (3, 24).
        D: Feed-through (zero), shape (3, 4).
        M: Mass matrix, shape (12, 12).
        K: Stiffness matrix, shape (12, 12).
        C_damping: Damping matrix, shape (12, 12).
        B_force: Generalised force per unit set-point [N/m], shape (12, 4).
        z0: Equilibrium coordinates [m], shape (12,).
        u0: Set-points holding it [m], shape (4,).
        pose0: Pose at the equilibrium ([m], [m], [rad]), shape (3,).
        kp: Servo stiffnesses [N/m], shape (4,).
        kv: Servo velocity gains [N s/m], shape (4,).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    M: np.ndarray
    K: np.ndarray
    C_damping: np.ndarray
    B_force: np.ndarray
    z0: np.ndarray
    u0: np.ndarray
    pose0: np.ndarray
    kp: np.ndarray
    kv: np.ndarray

    def eigenvalues(self) -> np.ndarray:
        """Continuous eigenvalues s [1/s], shape (24,), sorted by |s| (then imaginary part)."""
        s = np.linalg.eigvals(self.A)
        return s[np.lexsort((s.imag, np.abs(s)))]

    @property
    def force0(self) -> np.ndarray:
        """Servo forces at the equilibrium kp (u0 - rho0) [N], shape (4,) (the static loads)."""
        return self.kp * (self.u0 - self.z0[:4])

    def step(self, du: np.ndarray, duration: float, dt: float) -> StepResponse:
        """Response to the set-point step du at t = 0 from rest, sampled every dt.

        Exact for the linear model: x_{k+1} = e^{A dt} x_k + (int_0^dt e^{A s} ds) B du.

        Args:
            du: Set-point step [m], shape (4,).
            duration: Simulated time [s].
            dt: Sample interval [s].
        """
        n = round(duration / dt)
        du = np.asarray(du, dtype=float)
        aug = np.zeros((2 * N_Z + 1, 2 * N_Z + 1))
        aug[: 2 * N_Z, : 2 * N_Z] = self.A * dt
        aug[: 2 * N_Z, -1] = self.B @ du * dt
        E = _expm(aug)
        Phi, gamma = E[: 2 * N_Z, : 2 * N_Z], E[: 2 * N_Z, -1]
        X = np.zeros((n + 1, 2 * N_Z))
        for k in range(n):
            X[k + 1] = Phi @ X[k] + gamma
        force = self.force0 + self.kp * (du - X[:, :4]) - self.kv * X[:, N_Z : N_Z + 4]
        return StepResponse(np.arange(n + 1) * dt, X @ self.C.T, force)


def _expm(A: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (to round-off)."""
    norm = np.abs(A).sum(axis=1).max()
    k = max(0, int(np.ceil(np.log2(norm / 0.25))) if norm > 0.25 else 0)
    X = A / 2.0**k
    E = np.eye(len(A))
    term = np.eye(len(A))
    for j in range(1, 20):  # ||X|| <= 1/4: the remainder is below 1e-25
        term = term @ X / j
        E = E + term
    for _ in range(k):
        E = E @ E
    return E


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

    def pose(Z):
        om, up = _pose(Z, params)
        return np.concatenate([om, up], axis=-1)

    P0 = pose(z0)
    dP = _cs_jacobian(pose, z0)
    C = np.zeros((3, 2 * N_Z))
    C[:2, :N_Z] = dP[:2]
    C[2, :N_Z] = _angle_jacobian(P0[2:], dP[2:])
    pose0 = np.array([P0[0], P0[1], np.arctan2(P0[3], P0[2])])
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

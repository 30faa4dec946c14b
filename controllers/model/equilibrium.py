"""The equilibrium under gravity and tool loads: forward kinematics and Jacobian with the loads.

The paper's model (Eqs. 1-7) takes the passive shape from the springs alone. Under gravity, a
payload and a load at the tool the passive coordinates settle elsewhere. Here they are the
minimum, at fixed actuated lengths q, of

    V(z) = U_springs(z) + U_gravity(z) - W_load(z)

(``controllers.model.potential``) over the passive coordinates of
``controllers.model.stack_coordinates`` (Eq. 4's free sides and two rail shifts per cross;
z[:n_q] = q): the paper's robot has eight (``controllers.model.coordinates``), a stack of N
crosses 3 N_bars + N_cables + 2N. Without gravity the intermediate components decouple the
crosses (each rests at Eqs. 1-2); under gravity every cross carries the weight of those above
it, so the stages couple, and V is minimised over all of them at once. Newton's method on the
gradient (complex step, exact) and Hessian (central differences of it) starts from Eqs. 1-2.
Every function takes either robot: the paper's ``Params`` or a ``Stack``.
The equilibrium is stable when H_zz = d2V/dz_passive2 is positive definite; the actuator
forces are -dV/dq there.

``compliance`` gives the Cartesian stiffness at O_m (3x3) from the same Hessian.

The pose follows as ``forward_loaded``; its Jacobian (3 x n_q) by the implicit-function
theorem: the passive coordinates move with q as dz/dq = -H_zz^-1 H_zq, so

    J_loaded = d pose/dq + d pose/dz . dz/dq.

Numpy only.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.errors import InadmissibleError, TensegrityError
from controllers.model import dynamics, robots
from controllers.model.inertia import MassModel
from controllers.model.loads import Load
from controllers.model.potential import LoadedPotential
from controllers.model.stack import Robot
from controllers.model.stack_coordinates import (
    body_frames,
    layout,
    pose,
    pose_jacobian,
    tendon_lengths,
)
from controllers.model.stack_names import spring_tendon_names

__all__ = [
    "Compliance",
    "LoadedEquilibrium",
    "NoEquilibriumError",
    "compliance",
    "equilibrium_loaded",
    "forward_loaded",
    "jacobian_from",
    "jacobian_loaded",
    "passive",
    "project_to_pose_loaded",
]

_GRAD_TOL = 1e-9  # |dV/dz_passive| at convergence [N]


class NoEquilibriumError(TensegrityError):
    """Newton's method found no stable equilibrium of the passive coordinates."""


class LoadedEquilibrium(NamedTuple):
    """The loaded equilibrium at fixed actuated lengths.

    Attributes:
        z: Coordinates (``stack_coordinates``; the paper's ``coordinates.COORDINATES``) [m],
            shape (n_z,); z[:n_q] = q.
        pose: Pose of O_m [x, y, phi] ([m], [m], [rad]), shape (3,).
        hessian: d2V/dz2 [N/m...], shape (n_z, n_z) (no servo term).
        stable: H_zz (the passive block) positive definite.
        min_eigenvalue: Smallest eigenvalue of H_zz [N/m].
        actuator_tensions: Axial forces of the actuators bottom-up (the paper's [b1, b2, c1,
            c2]) = -dV/dq [N], tension positive (the bars are in compression, the cables must
            pull: > 0).
        spring_tensions: Elastic forces of the spring tendons
            (``stack_names.spring_tendon_names``; the paper's ten ``coordinates.TENDONS``) [N].
        iterations: Newton iterations taken.
        problems: Why the configuration is not admissible under the load (slack cables,
            springs out of range, instability), empty when it is.
    """

    z: np.ndarray
    pose: np.ndarray
    hessian: np.ndarray
    stable: bool
    min_eigenvalue: float
    actuator_tensions: np.ndarray
    spring_tensions: np.ndarray
    iterations: int
    problems: tuple[str, ...]


def _platform_axis(z: np.ndarray, model: LoadedPotential) -> np.ndarray:
    return np.real(body_frames(z, model.params)[model.platform][1])


def passive(robot: Robot) -> slice:
    """Where the passive coordinates are in z: ``slice(n_q, n_z)``."""
    return slice(robots.n_actuators(robot), layout(robot).n_z)


def equilibrium_loaded(
    q: np.ndarray,
    params: Robot,
    load: Load,
    mass: MassModel | None = None,
    z_guess: np.ndarray | None = None,
    max_iter: int = 50,
    hessian: np.ndarray | None = None,
) -> LoadedEquilibrium:
    """The equilibrium of the passive coordinates at actuated lengths q under the load.

    Minimises V over z[4:] by Newton's method with a backtracking line search (from Eqs. 1-2,
    or from ``z_guess``, e.g. the previous control tick's).

    Args:
        q: Actuator lengths [m], shape (n_q,) (admissible without load).
        params: The robot (``Params`` or ``Stack``).
        load: Gravity and tool loads.
        mass: Mass table figures (the payload included).
        z_guess: Starting coordinates [m], shape (n_z,) (its first n_q are replaced by q).
        max_iter: Newton iterations before giving up.
        hessian: A Hessian near the solution, shape (n_z, n_z) (e.g. the previous tick's): up
            to 10 chord steps with it first, and the result carries it (``stable`` and
            ``min_eigenvalue`` are then that matrix's); Newton's method if they fail.

    Raises:
        InadmissibleError: q violates a joint limit or the unloaded spring ranges.
        NoEquilibriumError: no convergence, or the minimum found is not strict (H_zz not
            positive definite): no stable equilibrium near Eqs. 1-2.
    """
    with np.errstate(invalid="ignore", divide="ignore"):  # a trial step may leave the domain
        return _equilibrium(np.asarray(q, dtype=float), params, load, mass, z_guess, max_iter,
                            hessian)  # fmt: skip


def _equilibrium(q, params, load, mass, z_guess, max_iter, hessian) -> LoadedEquilibrium:
    """``equilibrium_loaded``'s work (NaN of a step outside the geometry's domain: no
    convergence, never a result)."""
    nq, P = len(q), passive(params)
    if z_guess is None:
        problems = robots.admissibility(q, params)
        if problems:
            raise InadmissibleError("equilibrium_loaded(q): " + "; ".join(problems))
        z = dynamics.rest_coordinates(q, params)
    else:
        z = np.array(z_guess, dtype=float)
        z[:nq] = q
    model = LoadedPotential(params, load, mass)
    up_ref = _platform_axis(z, model)
    if hessian is not None:  # the chord method: cheap near a known equilibrium
        Hp = np.asarray(hessian)[P, P]
        zc = z.copy()
        for n in range(1, 11):
            G = model.gradient(zc, up_ref)
            if np.abs(G[P]).max() < _GRAD_TOL:
                eig = np.linalg.eigvalsh(Hp)
                return _result(zc, np.asarray(hessian), eig, -G[:nq], n, params)
            zc[P] -= np.linalg.solve(Hp, G[P])
    z, iterations = _newton(model, z, up_ref, max_iter, q)
    H = model.hessian(z, up_ref)
    eig = np.linalg.eigvalsh(H[P, P])
    tensions = -model.gradient(z, up_ref)[:nq]
    return _result(z, H, eig, tensions, iterations, params)


def _newton(
    model: LoadedPotential, z: np.ndarray, up_ref: np.ndarray, max_iter: int, q: np.ndarray
) -> tuple[np.ndarray, int]:
    """Newton's method on the passive coordinates: (z, iterations).

    Far from the minimum a backtracking line search on V keeps the steps descending; close to
    it (|grad| < 1e-3 N with H_zz positive definite) full steps converge quadratically, where
    V's decrease would be below its round-off.
    """
    P = slice(model.n_q, model.n_z)
    for n in range(1, max_iter + 1):
        g = model.gradient(z, up_ref)[P]
        if np.abs(g).max() < _GRAD_TOL:
            return z, n
        Hp = model.hessian(z, up_ref)[P, P]
        try:
            C = np.linalg.cholesky(Hp)
            step = -np.linalg.solve(C.T, np.linalg.solve(C, g))
            convex = True
        except np.linalg.LinAlgError:  # not convex here: a scaled gradient step
            step = -g / max(np.abs(np.diag(Hp)).max(), 1.0)
            convex = False
        if convex and np.abs(g).max() < 1e-3:
            z = z.copy()
            z[P] += step
            continue
        V0 = float(np.real(model.energy(z, up_ref)))
        a = 1.0
        while a > 1e-8:
            zn = z.copy()
            zn[P] += a * step
            with np.errstate(invalid="ignore"):  # a trial step may leave the geometry's domain
                Vn = float(np.real(model.energy(zn, up_ref)))
            if np.isfinite(Vn) and Vn <= V0 + 1e-4 * a * float(g @ step):
                break
            a *= 0.5
        else:
            raise NoEquilibriumError(f"equilibrium_loaded(q={q.tolist()}): line search failed")
        z = zn
    raise NoEquilibriumError(
        f"equilibrium_loaded(q={q.tolist()}): no convergence in {max_iter} iterations"
    )


def _result(z, H, eig, tensions, it, params: Robot) -> LoadedEquilibrium:
    k, l0, _ = dynamics.spring_table(params)
    ell = tendon_lengths(z, params)
    springs = k * (ell[: len(k)] - l0)
    problems = []
    stable = bool(eig[0] > 0)
    if not stable:
        problems.append(f"unstable: smallest eigenvalue of H_zz {eig[0]:.4g} N/m <= 0")
    names = robots.actuator_names(params)
    for i in robots.cable_actuators(params):
        if tensions[i] <= 0:
            problems.append(f"cable {names[i]} slack (tension {tensions[i]:.4g} N)")
    for name, ten in zip(spring_tendon_names(params), springs, strict=True):
        if ten < 0:
            problems.append(f"{name} shorter than its free length (tension {ten:.4g} N)")
    return LoadedEquilibrium(
        z, pose(z, params), H, stable, float(eig[0]), tensions, springs, it, tuple(problems)
    )


def forward_loaded(
    q: np.ndarray,
    params: Robot,
    load: Load,
    mass: MassModel | None = None,
    z_guess: np.ndarray | None = None,
) -> np.ndarray:
    """Pose [x, y, phi] ([m], [m], [rad]) of O_m at actuated lengths q under the load.

    With ``Load()`` and no payload this is ``robots.forward`` (Eqs. 5-7; a stack: the
    composition of its crosses).

    Args:
        q: Actuator lengths [m], shape (n_q,).
        params: The robot (``Params`` or ``Stack``).
        load: Gravity and tool loads.
        mass: Mass table figures (the payload included).
        z_guess: Starting coordinates [m], shape (n_z,).
    """
    return equilibrium_loaded(q, params, load, mass, z_guess).pose


def jacobian_from(eq: LoadedEquilibrium, params: Robot) -> np.ndarray:
    """d pose / dq at a loaded equilibrium, shape (3, n_q) (implicit-function theorem):
    J_loaded = D_q + D_z (-H_zz^-1 H_zq), D = d pose / dz.

    Args:
        eq: The equilibrium (``equilibrium_loaded``).
        params: The robot.
    """
    _, D = pose_jacobian(eq.z, params)
    H, P = eq.hessian, passive(params)
    nq = P.start
    dzdq = -np.linalg.solve(H[P, P], H[P, :nq])  # (n_z - n_q, n_q)
    return D[:, :nq] + D[:, P] @ dzdq


def jacobian_loaded(
    q: np.ndarray,
    params: Robot,
    load: Load,
    mass: MassModel | None = None,
    z_guess: np.ndarray | None = None,
) -> np.ndarray:
    """d forward_loaded / dq [m/m, rad/m], shape (3, n_q): dz/dq = -H_zz^-1 H_zq.

    With ``Load()`` and no payload this is ``robots.jacobian`` (Eqs. 8-12); the arguments
    are ``forward_loaded``'s.
    """
    return jacobian_from(equilibrium_loaded(q, params, load, mass, z_guess), params)


def project_to_pose_loaded(
    q0: np.ndarray,
    x_target: np.ndarray,
    params: Robot,
    load: Load,
    mass: MassModel | None = None,
    tol: float = 1e-10,
    max_iter: int = 30,
) -> np.ndarray:
    """Actuator lengths near q0 whose loaded pose is x_target: q <- q - J_loaded^+ (x - x*).

    Minimum-norm Gauss-Newton steps from q0 (e.g. the gravity-free optimum of a pose), so the
    result stays close to q0's place on the self-motion manifold.

    Args:
        q0: Starting lengths [m], shape (n_q,).
        x_target: Pose [x, y, phi] ([m], [m], [rad]), shape (3,).
        params: The robot.
        load: Gravity and tool loads.
        mass: Mass table figures (the payload included).
        tol: Largest |pose - x_target| at the end ([m] and [rad]).
        max_iter: Iterations before giving up.

    Raises:
        NoEquilibriumError: no convergence.
    """
    q = np.array(q0, dtype=float)
    z = None
    for _ in range(max_iter):
        eq = equilibrium_loaded(q, params, load, mass, z)
        z = eq.z
        r = eq.pose - np.asarray(x_target, dtype=float)
        if np.abs(r).max() < tol:
            return q
        q = q - np.linalg.pinv(jacobian_from(eq, params)) @ r
    raise NoEquilibriumError(f"project_to_pose_loaded: no convergence towards {x_target}")


class Compliance(NamedTuple):
    """Small-displacement compliance of the pose of O_m under a wrench at O_m.

    Attributes:
        compliance: C = D (H + K_servo)^-1 D^T [m/N, m/(N m), rad/(N m)], shape (3, 3): the
            pose change (dx, dy, dphi) per wrench (F_x, F_y, tau) applied at O_m.
        stiffness: Its inverse, the Cartesian stiffness at O_m [N/m, N, N m/rad], (3, 3).
    """

    compliance: np.ndarray
    stiffness: np.ndarray


def compliance(eq: LoadedEquilibrium, params: Robot, kp: np.ndarray | None = None) -> Compliance:
    """The Cartesian compliance and stiffness at O_m of a loaded equilibrium.

    A wrench w = (F_x, F_y, tau) at O_m does the generalised force D^T w on the coordinates
    (D = d pose/dz, shape (3, n_z)); the structure answers with dz = (H + K_servo)^-1 D^T w,
    H the loaded potential's Hessian (springs, gravity, loads: its pre-stress included) and
    K_servo = diag(kp) on the actuated lengths (the position servos' stiffness: the lengths
    yield by force/kp, as the plant's do). The pose moves by D dz.

    Args:
        eq: The equilibrium (``equilibrium_loaded``).
        params: The robot.
        kp: Servo stiffnesses [N/m], shape (n_q,) (``dynamics.ServoGains``' by default;
            ``np.full(n_q, np.inf)`` holds the lengths rigidly).
    """
    if kp is None:
        kp = dynamics.ServoGains().kp_of(params)
    kp = np.asarray(kp, dtype=float)
    _, D = pose_jacobian(eq.z, params)
    P = passive(params)
    if np.isinf(kp).all():
        Dp, H = D[:, P], eq.hessian[P, P]
    else:
        Dp, H = D, eq.hessian + np.diag(np.concatenate([kp, np.zeros(P.stop - P.start)]))
    C = Dp @ np.linalg.solve(H, Dp.T)
    C = 0.5 * (C + C.T)
    return Compliance(C, np.linalg.inv(C))

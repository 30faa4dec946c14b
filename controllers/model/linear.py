"""The linearised plant as a state-space model: dx/dt = A x + B du, pose = C x + D du.

``controllers.model.dynamics.linearize`` builds it about an equilibrium (state x = the
deviations of the 12 coordinates of ``controllers.model.coordinates`` and their rates; a
stack's, ``controllers.model.stack_dynamics``: its n_z coordinates, the 2N actuated ones
first); its exact step response uses the matrix exponential ``expm``. Numpy only.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["LinearModel", "StepResponse", "expm"]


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

    State x = [dz, dz/dt] (deviations of the n_z coordinates and their rates), shape (2 n_z,)
    (the paper's robot: n_z = 12, ``COORDINATES``); input du = deviation of the nu set-points
    (the paper's ``[rho_b1, rho_b2, rho_c1, rho_c2]``) from u0 [m]; output the deviation of the
    pose [x, y, phi] ([m], [m], [rad]) from pose0. The shapes below are the paper's (n_z = 12,
    nu = 4).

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
        """Servo forces at the equilibrium kp (u0 - rho0) [N], shape (nu,) (the static loads)."""
        return self.kp * (self.u0 - self.z0[: len(self.u0)])

    def step(self, du: np.ndarray, duration: float, dt: float) -> StepResponse:
        """Response to the set-point step du at t = 0 from rest, sampled every dt.

        Exact for the linear model: x_{k+1} = e^{A dt} x_k + (int_0^dt e^{A s} ds) B du.

        Args:
            du: Set-point step [m], shape (nu,).
            duration: Simulated time [s].
            dt: Sample interval [s].
        """
        n = round(duration / dt)
        du = np.asarray(du, dtype=float)
        nz, nu = len(self.z0), len(self.u0)
        aug = np.zeros((2 * nz + 1, 2 * nz + 1))
        aug[: 2 * nz, : 2 * nz] = self.A * dt
        aug[: 2 * nz, -1] = self.B @ du * dt
        E = expm(aug)
        Phi, gamma = E[: 2 * nz, : 2 * nz], E[: 2 * nz, -1]
        X = np.zeros((n + 1, 2 * nz))
        for k in range(n):
            X[k + 1] = Phi @ X[k] + gamma
        force = self.force0 + self.kp * (du - X[:, :nu]) - self.kv * X[:, nz : nz + nu]
        return StepResponse(np.arange(n + 1) * dt, X @ self.C.T, force)


def expm(A: np.ndarray) -> np.ndarray:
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

"""The potential under gravity and tool loads: V(z) = U_springs(z) + U_gravity(z) - W_load(z).

Over the coordinates z of ``controllers.model.stack_coordinates`` (the paper's robot: the 12
of ``controllers.model.coordinates``; a stack of N crosses: 4N + 3 N_bars + N_cables):
U_springs is ``dynamics.potential`` (every cross's Eq. 4 U plus the half springs' rail terms),
U_gravity = -sum_b m_b g . c_b(z) over the bodies of
``controllers.model.stack_inertia.stack_mass_distribution`` (every stage's bars, nodes and
components, the payload included), and W_load = F . O_m + tau phi - k_t/2 d^2
(``controllers.model.loads.Load``, at the platform on top). Its gradient is a complex step
(exact), its Hessian central differences of that gradient. ``controllers.model.equilibrium``
minimises it. Numpy only.
"""

from __future__ import annotations

import numpy as np

from controllers.model import dynamics
from controllers.model.coordinates import centre_of_mass
from controllers.model.inertia import MassModel
from controllers.model.loads import Load
from controllers.model.stack import Robot
from controllers.model.stack_coordinates import body_frames, layout
from controllers.model.stack_inertia import stack_mass_distribution
from controllers.model.stack_names import stage_names

__all__ = ["LoadedPotential", "loaded_potential"]

_H_CS = 1e-30  # complex step
_H_FD = 1e-6  # central differences of the gradient [m]


class LoadedPotential:
    """V(z) with its fixed data (springs, masses, load), built once per solve.

    Args:
        params: The robot: the paper's ``Params`` or a ``Stack``.
        load: Gravity and tool loads.
        mass: Mass table figures (the payload included).

    Attributes:
        n_z: Number of coordinates; n_q: of actuated ones (z[:n_q] = q).
        platform: Name of the body the tool loads act on.
    """

    def __init__(self, params: Robot, load: Load, mass: MassModel | None) -> None:
        self.params = params
        self.load = load
        self.n_z = layout(params).n_z
        self.n_q = 2 * len(stage_names(params))
        self.platform = stage_names(params)[-1].component
        bodies = stack_mass_distribution(params, mass)
        self.names = list(bodies)
        self.mass = np.array([bodies[n].mass for n in self.names])
        self.com = np.array([bodies[n].com for n in self.names])
        self.g = np.asarray(load.gravity, dtype=float)
        self.force = np.asarray(load.force, dtype=float)
        self.anchor = np.asarray(load.anchor, dtype=float)

    def energy(self, Z: np.ndarray, up_ref: np.ndarray) -> np.ndarray:
        """V(Z) [J] for Z shape (..., n_z), complex allowed; up_ref fixes phi's branch."""
        p, ld = self.params, self.load
        V = dynamics.potential(Z, Z[..., : self.n_q], p)  # springs only: no servo term
        fr = body_frames(Z, p)
        if ld.has_gravity:
            for n, m, c in zip(self.names, self.mass, self.com, strict=True):
                V = V - m * (centre_of_mass(fr, n, c) @ self.g)
        om, up = fr[self.platform]
        if ld.has_tool_load:
            # phi - phi_ref, analytic in Z: atan(cross / dot) with the reference axis
            dphi = np.arctan(
                (up_ref[0] * up[..., 1] - up_ref[1] * up[..., 0])
                / (up_ref[0] * up[..., 0] + up_ref[1] * up[..., 1])
            )
            V = V - om @ self.force - ld.torque * dphi
        if ld.tissue_stiffness:
            t = np.stack([-up[..., 1], up[..., 0]], axis=-1)  # the tool: platform normal
            v = self.anchor - om
            vt = v[..., 0] * t[..., 0] + v[..., 1] * t[..., 1]
            d2 = v[..., 0] ** 2 + v[..., 1] ** 2 - vt**2
            V = V + 0.5 * ld.tissue_stiffness * d2
        return V

    def gradient(self, z: np.ndarray, up_ref: np.ndarray) -> np.ndarray:
        """dV/dz [N] at real z, shape (..., n_z) -> (..., n_z) (complex step)."""
        Z = np.asarray(z, dtype=complex)[..., None, :] + 1j * _H_CS * np.eye(self.n_z)
        return np.imag(self.energy(Z, up_ref)) / _H_CS

    def hessian(self, z: np.ndarray, up_ref: np.ndarray) -> np.ndarray:
        """d2V/dz2, shape (n_z, n_z): central differences of the exact gradient."""
        n = self.n_z
        E = _H_FD * np.eye(n)
        G = self.gradient(np.concatenate([z + E, z - E]), up_ref)
        H = (G[:n] - G[n:]).T / (2 * _H_FD)
        return 0.5 * (H + H.T)


def loaded_potential(
    z: np.ndarray, params: Robot, load: Load, mass: MassModel | None = None
) -> float:
    """V(z) = U_springs + U_gravity - W_load [J], up to a constant (the torque's reference).

    Args:
        z: Coordinates (``controllers.model.stack_coordinates``) [m], shape (n_z,).
        params: The robot (``Params`` or ``Stack``).
        load: Gravity and tool loads.
        mass: Mass table figures (the payload included).
    """
    z = np.asarray(z, dtype=float)
    return float(LoadedPotential(params, load, mass).energy(z, np.array([1.0, 0.0])))

"""The plant's physics step as a map of the state, linearised by finite differences.

``mujoco.mjd_transitionFD`` linearises every integrator but RK4 (it differentiates one Euler or
implicit step); the integration study (docs/integration.md) compares all five, so it
differentiates the step map itself: x+ = F(x), x = (qpos, qvel) (every joint of the plant is a
hinge or a slide, so qpos has nv entries), by centred differences of ``mj_step`` from the same
saved state (warm start included). The continuous eigenvalues are s = log(lambda) / dt, the
spectral radius max |lambda| says whether the step is stable there (< 1).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from controllers.model.dynamics import match_modes
from tensegrity_sim.analyses.plant_dynamics import S_MAX
from tensegrity_sim.plant.plant import Plant

__all__ = ["ModeError", "StepSpectrum", "slow_mode_error", "step_matrix", "step_spectrum"]


def step_matrix(plant: Plant, eps: float = 1e-6) -> np.ndarray:
    """dF/dx of one physics step at the plant's current state, shape (2 nv, 2 nv).

    Column j is (F(x + eps e_j) - F(x - eps e_j)) / (2 eps), each F one ``mj_step`` from the
    state saved on entry (restored afterwards), commands held.

    Args:
        plant: The plant; its model's qpos must have nv entries (hinges and slides only).
        eps: The perturbation [m, rad, m/s, rad/s].
    """
    m, d = plant.model, plant.data
    nv = m.nv
    if m.nq != nv:
        raise ValueError(f"step_matrix: nq = {m.nq} != nv = {nv} (ball or free joints)")
    s0 = plant.get_state()
    cols = np.empty((2 * nv, 2 * nv))
    try:
        for j in range(2 * nv):
            out = []
            for sign in (1.0, -1.0):
                plant.set_state(s0)
                (d.qpos if j < nv else d.qvel)[j % nv] += sign * eps
                mujoco.mj_step(m, d)
                out.append(np.concatenate([d.qpos, d.qvel]))
            cols[:, j] = (out[0] - out[1]) / (2 * eps)
    finally:
        plant.set_state(s0)
    return cols


class StepSpectrum(NamedTuple):
    """The linearised step's eigenvalues.

    Attributes:
        s: Continuous eigenvalues log(lambda) / dt [1/s], shape (2 nv,), by |s| then Im s.
        radius: Spectral radius max |lambda| of the step (< 1: stable there).
    """

    s: np.ndarray
    radius: float


def step_spectrum(plant: Plant, eps: float = 1e-6) -> StepSpectrum:
    """The continuous eigenvalues and the spectral radius of the plant's step at its state."""
    lam = np.linalg.eigvals(step_matrix(plant, eps))
    s = np.log(lam.astype(complex)) / plant.timestep
    return StepSpectrum(s[np.lexsort((s.imag, np.abs(s)))], float(np.abs(lam).max()))


class ModeError(NamedTuple):
    """A spectrum's slow modes against a reference's.

    Attributes:
        error: Largest relative error |s - s_ref| / |s_ref| over the reference's slow modes
            (|s_ref| < s_max), each matched to a distinct eigenvalue of the spectrum.
        spurious: Eigenvalues of the spectrum with |s| < s_max that no slow reference mode
            matched (a fast mode the step maps into the slow band).
    """

    error: float
    spurious: int


def slow_mode_error(s_reference: np.ndarray, s: np.ndarray, s_max: float = S_MAX) -> ModeError:
    """The slow modes (|s| < s_max [1/s]) of a reference spectrum against a spectrum's."""
    ref = np.asarray(s_reference, dtype=complex)
    ref = ref[np.abs(ref) < s_max]
    idx, err = match_modes(ref, s)
    slow = set(np.flatnonzero(np.abs(s) < s_max).tolist())
    return ModeError(float(err.max()), len(slow - set(idx.tolist())))

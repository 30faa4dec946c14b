"""The plant's small motions as MuJoCo simulates them, for the dynamic validation.

MuJoCo's own linearisation (``mujoco_eigenvalues``: ``mjd_transitionFD``, continuous
s = log(lambda) / dt), the one-to-one matching of a model's slow modes to it
(``compare_spectra``), the plant brought to rest (``settle``) and a set-point step's pose
transient (``step_transient``, integrated with a finer step while the servos ring) with its
error against a prediction (``step_error``). ``tensegrity_sim.analyses.validate_dynamics``
compares them with ``controllers.model.dynamics``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from controllers.model import dynamics
from tensegrity_sim.plant.plant import Plant

__all__ = [
    "FAST_WINDOW",
    "S_MAX",
    "compare_spectra",
    "mujoco_eigenvalues",
    "settle",
    "step_error",
    "step_transient",
]

S_MAX = 100.0  # [1/s]: the modes compared are the slower ones (the servos' are ~3000 1/s)
# The servos' modes (|s| up to ~3000 1/s) ring for a few ms after a step: MuJoCo integrates
# that start with a finer step.
FAST_WINDOW = 0.05  # [s]


def mujoco_eigenvalues(plant: Plant, timestep: float | None = None) -> np.ndarray:
    """Continuous eigenvalues s = log(lambda) / dt of MuJoCo's linearised step [1/s], by |s|.

    ``mjd_transitionFD`` (centred differences) at the plant's current state; with timestep,
    the model's ``opt.timestep`` is set to it for the linearisation and restored afterwards.
    """
    m, d = plant.model, plant.data
    old = m.opt.timestep
    dt = old if timestep is None else timestep
    A = np.zeros((2 * m.nv + m.na, 2 * m.nv + m.na))
    try:
        m.opt.timestep = dt
        mujoco.mjd_transitionFD(m, d, 1e-6, True, A, None, None, None)
    finally:
        m.opt.timestep = old
    s = np.log(np.linalg.eigvals(A).astype(complex)) / dt
    return s[np.lexsort((s.imag, np.abs(s)))]


def compare_spectra(
    s_model: np.ndarray, s_mujoco: np.ndarray, s_max: float = S_MAX
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pair every mode with |s| < s_max of either spectrum with one of the other, one to one.

    MuJoCo's slow modes are matched against all the model's (greedy by relative error); a slow
    model mode left unmatched (a mode near s_max on one side only) is then matched against the
    MuJoCo modes still free.

    Returns:
        (model modes, MuJoCo modes, relative errors |s_model - s_mujoco| / |s_mujoco|), each
        shape (k,), in order of |s_mujoco|.
    """
    s_model = np.asarray(s_model, dtype=complex)
    s_mujoco = np.asarray(s_mujoco, dtype=complex)
    slow = np.flatnonzero(np.abs(s_mujoco) < s_max)
    i_mod, _ = dynamics.match_modes(s_mujoco[slow], s_model)
    i_mj = list(slow)
    i_mod = list(i_mod)
    extra = [j for j in np.flatnonzero(np.abs(s_model) < s_max) if j not in i_mod]
    if extra:
        free = np.array([j for j in range(len(s_mujoco)) if j not in i_mj])
        k, _ = dynamics.match_modes(s_model[extra], s_mujoco[free])
        i_mod += extra
        i_mj += list(free[k])
    a, b = s_model[i_mod], s_mujoco[i_mj]
    order = np.argsort(np.abs(b), kind="stable")
    a, b = a[order], b[order]
    return a, b, np.abs(a - b) / np.abs(b)


def settle(plant: Plant, *, tol: float = 1e-6, max_time: float = 10.0) -> float:
    """Step until max |qvel| < tol (at least 2 s, at most max_time); return max |qvel|."""
    chunk = max(1, round(0.5 / plant.timestep))
    t0 = plant.time
    while True:
        plant.step(chunk)
        v = float(np.abs(plant.data.qvel).max())
        if (plant.time - t0 >= 2.0 and v < tol) or plant.time - t0 >= max_time:
            return v


def step_transient(
    plant: Plant,
    state: np.ndarray,
    u0: np.ndarray,
    du: np.ndarray,
    duration: float,
    sample_dt: float,
    steps: tuple[float, float],
):
    """Pose deviations and servo forces after a set-point step from a saved state.

    Args:
        plant: The plant (its time step is restored afterwards).
        state: The state to start from (``Plant.get_state``, at rest).
        u0: The set-points holding it [m], shape (nu,).
        du: The set-point step [m], shape (nu,).
        duration: Length of the transient [s].
        sample_dt: Sample interval [s], a multiple of both steps.
        steps: (time step during the first FAST_WINDOW, time step afterwards) [s].

    Returns:
        (pose deviations ([m], [m], [rad]), shape (n, 3); servo forces [N], shape (n, nu)).
    """
    own = plant.model.opt.timestep
    plant.set_state(state)
    pose0 = plant.pose()
    plant.command(u0 + du)
    n = round(duration / sample_dt)
    poses = np.empty((n, 3))
    forces = np.empty((n, len(u0)))
    try:
        for k in range(n):
            dt = steps[0] if k * sample_dt < FAST_WINDOW - 1e-12 else steps[1]
            plant.model.opt.timestep = dt
            plant.step(round(sample_dt / dt))
            poses[k] = plant.pose() - pose0
            forces[k] = plant.data.actuator_force[list(plant.ids.actuator)]
    finally:
        plant.model.opt.timestep = own
    return poses, forces


def step_error(y_mj: np.ndarray, y_lin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per channel, max_t |y_mj - y_lin| / max_t |y_mj| and the peak max_t |y_mj|, (3,) each."""
    peak = np.abs(y_mj).max(axis=0)
    return np.abs(y_mj - y_lin).max(axis=0) / peak, peak

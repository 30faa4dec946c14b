"""Static validation of the plant: settled MuJoCo poses against the analytic forward model."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.errors import SimulationError
from controllers.model import kinematics, stack_kinematics, stack_statics
from controllers.model.kinematics import sample_admissible
from controllers.model.params import Params
from controllers.model.stack import Robot, Stack
from tensegrity_sim.io.progress import Progress
from tensegrity_sim.plant.mjcf import ModelOptions, reference_q
from tensegrity_sim.plant.plant import Plant
from tensegrity_sim.plant.stack_plant import make_plant

__all__ = [
    "BOUNDS",
    "ValidationReport",
    "pose_within_bounds",
    "ramp_and_settle",
    "sample_admissible",
    "validate",
]

# Pass bounds of `tensegrity-sim validate` (issue 3): position [m], angle [rad].
BOUNDS = {"position_m": 1e-5, "angle_rad": np.radians(1e-3)}


class ValidationReport(NamedTuple):
    """Outcome of ``validate`` (per-sample arrays have shape (n,)).

    Attributes:
        q: Commanded configurations [m], shape (n, 2N).
        position_error: |O_m(sim) - O_m(forward(measured q))| [m].
        angle_error: |phi(sim) - phi(forward(measured q))| [rad].
        tracking_error: max |measured q - commanded q| per sample [m] (servo compliance).
        min_cable_tension: Smallest cable pull per sample [N] (inf for a stack of bar
            crosses: it has no cables).
        failures: Messages of samples that raised (warnings, flips), empty when none.
    """

    q: np.ndarray
    position_error: np.ndarray
    angle_error: np.ndarray
    tracking_error: np.ndarray
    min_cable_tension: np.ndarray
    failures: list[str]

    def passed(self) -> bool:
        """All bounds met: position, angle, taut cables, no failures."""
        return (
            not self.failures
            and pose_within_bounds(self.position_error, self.angle_error)
            and float(self.min_cable_tension.min()) > 0.0
        )


def pose_within_bounds(position_error: np.ndarray, angle_error: np.ndarray) -> bool:
    """At least one sample, and every sample's pose error within ``BOUNDS``.

    Args:
        position_error: Position errors [m], shape (n,).
        angle_error: Angle errors [rad], shape (n,).
    """
    return (
        len(position_error) > 0
        and float(position_error.max()) <= BOUNDS["position_m"]
        and float(angle_error.max()) <= BOUNDS["angle_rad"]
    )


def ramp_and_settle(
    plant: Plant,
    q_target: np.ndarray,
    *,
    ramp_time: float = 1.0,
    min_settle: float = 3.0,
    max_settle: float = 15.0,
    tol: float = 1e-9,
) -> None:
    """Ramp the commands smoothly to q_target, then step until the pose stops moving.

    The ramp is a smoothstep so the servos see no velocity jump (a step can flip the cable
    cross to its mirror branch). Settling ends once the pose moved less than ``tol`` [m, rad]
    over 0.5 s, after at least ``min_settle`` and at most ``max_settle`` seconds. The plant
    is driven by the control tick's primitives (``command``, ``advance``, ``read``); at the
    end every reading (pose, lengths, forces) belongs to the settled state.
    """
    q0 = np.array(plant.commanded())
    dq = np.asarray(q_target, dtype=float) - q0
    n = max(1, round(ramp_time / plant.timestep))
    for i in range(1, n + 1):  # one tick per physics step
        a = i / n
        plant.command(q0 + dq * (a * a * (3.0 - 2.0 * a)))
        plant.advance()
    chunk = max(1, round(0.5 / plant.timestep))
    t_end = plant.time
    last = np.array(plant.read().pose)
    while plant.time - t_end < max_settle:
        plant.advance(chunk)
        now = np.array(plant.read().pose)
        if plant.time - t_end >= min_settle and np.abs(now - last).max() < tol:
            break
        last = now
    plant.forward()


def validate(
    params: Robot | None = None,
    samples: int = 100,
    seed: int = 0,
    options: ModelOptions | None = None,
    progress: bool | None = None,
) -> ValidationReport:
    """Settle the plant at random admissible configurations and compare with forward().

    Each sample starts from a reset at the model's reference configuration, ramps the commands
    to the sample, settles, and compares ``pose()`` with ``forward(measured_q())``: the
    paper's closed form, or a stack's composition of its crosses
    (``controllers.model.stack_kinematics``). A stack is ramped over 3 s (a taller, softer
    stack overshoots a 1 s ramp: six 0.5-scale cable crosses flipped a cross near its flat
    configuration) and settles for up to 60 s (its slowest modes are slower than the paper's:
    e.g. -0.37 +- 3.5i 1/s for the four-stage test stack).
    """
    p = params or Params()
    rng = np.random.default_rng(seed)
    stack = isinstance(p, Stack)
    if stack:
        qs = stack_statics.sample_admissible(p, samples, rng, margin=1e-3)
        forward = stack_kinematics.forward
    else:
        qs = sample_admissible(p, samples, rng, margin=1e-3)
        forward = kinematics.forward
    plant = make_plant(p, options)
    q_start = reference_q(p)
    pos, ang, trk, ten, fails = [], [], [], [], []
    with Progress(samples, "validate", enabled=progress) as bar:
        for i, q in enumerate(qs):
            plant.reset(q_start)
            try:
                if stack:
                    ramp_and_settle(plant, q, ramp_time=3.0, max_settle=60.0)
                else:
                    ramp_and_settle(plant, q)
            except SimulationError as e:
                fails.append(f"sample {i} q={np.round(q, 6).tolist()}: {e}")
                pos.append(np.inf), ang.append(np.inf), trk.append(np.inf), ten.append(0.0)
                continue
            qm = plant.measured_q()
            e = plant.pose() - forward(qm, p)
            pos.append(float(np.hypot(e[0], e[1])))
            ang.append(abs(float(e[2])))
            trk.append(float(np.abs(qm - q).max()))
            cables = plant.tensions().cables
            ten.append(float(cables.min()) if len(cables) else np.inf)
            bar.update(i + 1, f"max pos err {max(pos) * 1e3:.5f} mm")
    return ValidationReport(qs, np.array(pos), np.array(ang), np.array(trk), np.array(ten), fails)

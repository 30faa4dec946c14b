"""Validation under gravity and tool loads: the settled MuJoCo plant against ``forward_loaded``.

At each seeded admissible configuration q the plant is reset to the gravity-free equilibrium of
q (servos preloaded), gravity and the tool load are faded in over ``RAMP_TIME`` (a smoothstep
of ``opt.gravity`` and ``xfrc_applied``: no drop transient), and the plant settles; the settled
pose is compared with ``controllers.model.equilibrium.forward_loaded(measured q)``: the servos yield
by force/kp, so the analytic model is evaluated at the lengths the plant has, not at the set-
points. With a tissue load, each sample's anchor is a point ``TISSUE_OFFSET`` beside the
gravity-free tool axis, ``TISSUE_DEPTH`` along it from O_m (the tissue then pulls).
Configurations whose loaded equilibrium is not admissible (a slack cable, a spring below its
free length, H_zz not positive definite, no equilibrium) or whose servo forces exceed their
ranges or whose cables pull less than ``CABLE_MARGIN`` are counted and skipped: under gravity
the admissible set shrinks. The robot is the paper's or any stack (``make_plant``; the loaded
equilibrium of every cross at once).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import numpy as np

from controllers.errors import SimulationError
from controllers.model import robots
from controllers.model.equilibrium import (
    LoadedEquilibrium,
    NoEquilibriumError,
    equilibrium_loaded,
)
from controllers.model.inertia import MassModel
from controllers.model.loads import Load, gravity_vector
from controllers.model.params import Params
from controllers.model.stack import Robot
from tensegrity_sim.analyses.validate import BOUNDS, pose_within_bounds
from tensegrity_sim.io.progress import Progress
from tensegrity_sim.plant.mjcf import ModelOptions
from tensegrity_sim.plant.plant import Plant
from tensegrity_sim.plant.stack_plant import make_plant

__all__ = [
    "CABLE_MARGIN",
    "RAMP_TIME",
    "GravityReport",
    "format_report",
    "settle_loaded",
    "tissue_anchor",
    "validate_gravity",
]

RAMP_TIME = 3.0  # [s] fade-in of gravity and the tool load (1 s flipped a near-slack cable)
# Smallest cable pull of a compared sample [N]: nearer to slack, the plant's pull-only cable
# lets go under the smallest transient (m_p = 1 kg: 0.1 N and 0.02 N flipped the cable cross
# during the fade-in); the analytic model holds every length fixed and cannot see that.
CABLE_MARGIN = 1.0
# Settling: the slowest mode of controllers.model.dynamics is the rocking pair, |Re s| = 3.4 1/s
# (Table 1) down to 1.4 1/s (m_p = 1 kg): 5 s brings a 30 mm sag to e^-7 of it or less; then
# until the pose moves less than SETTLE_TOL over 0.5 s (at most MAX_SETTLE).
MIN_SETTLE = 5.0  # [s]
MAX_SETTLE = 20.0  # [s]
SETTLE_TOL = 1e-10  # [m, rad]
TISSUE_DEPTH = 0.2  # [m] from O_m along the tool axis
TISSUE_OFFSET = 0.005  # [m] beside it


class GravityReport(NamedTuple):
    """Outcome of ``validate_gravity`` (per compared sample: shape (n,)).

    Attributes:
        q: Compared configurations (set-points) [m], shape (n, n_q).
        position_error: |O_m(sim) - O_m(forward_loaded(measured q))| [m].
        angle_error: |phi(sim) - phi(forward_loaded(measured q))| [rad].
        sag: |O_m(forward_loaded) - O_m(forward)| at the measured q [m]: what the
            gravity-free model misses.
        sag_angle: The same for phi [rad].
        min_cable_tension: Smallest cable pull in the plant per sample [N].
        model_tension_error: max |actuator force(sim) - (-dV/dq)| per sample [N].
        skipped: Messages of drawn configurations not compared (inadmissible under the load).
        failures: Messages of samples that raised in the plant (warnings, flips).
    """

    q: np.ndarray
    position_error: np.ndarray
    angle_error: np.ndarray
    sag: np.ndarray
    sag_angle: np.ndarray
    min_cable_tension: np.ndarray
    model_tension_error: np.ndarray
    skipped: list[str]
    failures: list[str]

    def passed(self) -> bool:
        """Every compared sample within the bounds, none failed, at least one compared."""
        return not self.failures and pose_within_bounds(self.position_error, self.angle_error)


def settle_loaded(plant: Plant, load: Load, ramp_time: float = RAMP_TIME) -> None:
    """Fade gravity and the tool load in over ramp_time, then step until the pose rests."""
    m, d = plant.model, plant.data
    g_full = m.opt.gravity.copy()
    f_full = d.xfrc_applied.copy()
    n = max(1, round(ramp_time / plant.timestep))
    for i in range(1, n + 1):
        a = i / n
        s = a * a * (3.0 - 2.0 * a)
        m.opt.gravity[:] = s * g_full
        d.xfrc_applied[:] = s * f_full
        plant.step()
    chunk = max(1, round(0.5 / plant.timestep))
    t0 = plant.time
    last = plant.pose()
    while plant.time - t0 < MAX_SETTLE:
        plant.step(chunk)
        now = plant.pose()
        if plant.time - t0 >= MIN_SETTLE and np.abs(now - last).max() < SETTLE_TOL:
            break
        last = now


def tissue_anchor(q: np.ndarray, params: Robot) -> tuple[float, float]:
    """The validation's tissue anchor for q: beside the gravity-free tool axis [m]."""
    x, y, phi = robots.forward(q, params)
    n = np.array([-math.sin(phi), math.cos(phi)])  # the tool: the platform normal
    t = np.array([math.cos(phi), math.sin(phi)])
    a = np.array([x, y]) + TISSUE_DEPTH * n + TISSUE_OFFSET * t
    return (float(a[0]), float(a[1]))


def validate_gravity(
    params: Robot | None = None,
    samples: int = 50,
    seed: int = 0,
    payload: float = 0.0,
    load: Load | None = None,
    options: ModelOptions | None = None,
    progress: bool | None = None,
) -> GravityReport:
    """Compare the settled plant with ``forward_loaded`` at seeded configurations.

    Draws configurations (``robots.sample_admissible``, 1 mm margin, ``seed``) until
    ``samples`` admissible-under-load ones are compared (at most 10 x samples drawn).

    Args:
        params: The robot: ``Params`` (Table 1 by default) or a ``Stack``.
        samples: Configurations to compare.
        seed: Random seed.
        payload: Mass at O_m [kg].
        load: Gravity and tool loads; default gravity along the paper's -y.
        options: Numerical settings of the model.
        progress: Show a progress bar (None: when on a terminal).
    """
    p = params or Params()
    ld = load or Load(gravity=gravity_vector())
    mass = MassModel(payload=payload)
    o = options or ModelOptions()
    plant = make_plant(p, o, mass=mass, load=ld)
    cables = robots.cable_actuators(p)
    fmax = np.array([o.cable_force_max if i in cables else o.bar_force_max
                     for i in range(robots.n_actuators(p))])  # fmt: skip
    g_model = plant.model.opt.gravity.copy()
    rng = np.random.default_rng(seed)
    qs = robots.sample_admissible(p, 10 * samples, rng, margin=1e-3)
    out = {k: [] for k in _FIELDS}
    skipped, failures = [], []
    with Progress(samples, "validate --gravity", enabled=progress) as bar:
        for i, q in enumerate(qs):
            if len(out["q"]) + len(failures) >= samples:
                break
            tag = f"sample {i} q={np.round(q * 1e3, 2).tolist()} mm"
            if ld.has_tissue:
                ld = _move_tissue_anchor(plant, ld, tissue_anchor(q, p))
            eq, why = _loaded_equilibrium(q, p, ld, mass, fmax)
            if eq is None:
                skipped.append(f"{tag}: {why}")
                continue
            plant.model.opt.gravity[:] = g_model
            plant.reset(q, loaded=False)  # the model's answer is not the plant's start
            try:
                settle_loaded(plant, ld)
            except SimulationError as e:
                failures.append(f"{tag}: {e}")
                continue
            for k, v in _compare(plant, q, eq, ld, mass).items():
                out[k].append(v)
            bar.update(len(out["q"]), f"max pos err {max(out['pos']) * 1e3:.5f} mm")
    plant.model.opt.gravity[:] = g_model
    arr = {k: np.array(v) for k, v in out.items()}
    return GravityReport(
        arr["q"].reshape(-1, robots.n_actuators(p)), arr["pos"], arr["ang"], arr["sag"],
        arr["sag_ang"], arr["ten"], arr["terr"], skipped, failures,
    )  # fmt: skip


_FIELDS = ("q", "pos", "ang", "sag", "sag_ang", "ten", "terr")  # one sample's figures


def _move_tissue_anchor(plant: Plant, load: Load, anchor: tuple[float, float]) -> Load:
    """The load with its tissue anchored at anchor [m], in the plant's load and model too."""
    load = dataclasses.replace(load, anchor=anchor)
    plant.load = load
    a = plant.model.site("tissue_anchor").id
    plant.model.site_pos[a] = [anchor[0], 0.0, anchor[1]]
    return load


def _loaded_equilibrium(
    q: np.ndarray, params: Robot, load: Load, mass: MassModel, fmax: np.ndarray
) -> tuple[LoadedEquilibrium | None, str]:
    """The loaded equilibrium of q if the sample is compared, else (None, why it is skipped):
    no equilibrium, inadmissible under the load, a cable near slack or a servo near its range
    (fmax [N], shape (n_q,))."""
    try:
        eq = equilibrium_loaded(q, params, load, mass)
    except NoEquilibriumError as e:
        return None, str(e)
    if eq.problems:
        return None, "; ".join(eq.problems)
    pulls = eq.actuator_tensions[list(robots.cable_actuators(params))]
    if pulls.size and pulls.min() < CABLE_MARGIN:
        return None, (f"a cable pulls less than {CABLE_MARGIN:g} N "
                      f"{np.round(pulls, 3).tolist()} N")  # fmt: skip
    if (np.abs(eq.actuator_tensions) > 0.9 * fmax).any():
        return None, (f"servo force beyond 90 % of its range "
                      f"{np.round(eq.actuator_tensions, 1).tolist()} N")  # fmt: skip
    return eq, ""


def _compare(
    plant: Plant, q: np.ndarray, eq: LoadedEquilibrium, load: Load, mass: MassModel
) -> dict[str, Any]:
    """The settled plant against ``forward_loaded(measured q)``: one sample's ``_FIELDS``."""
    p = plant.params
    qm = plant.measured_q()
    e_m = equilibrium_loaded(qm, p, load, mass, eq.z)
    err = plant.pose() - e_m.pose
    free = robots.forward(qm, p)
    axial = plant.ids.axial_forces(plant.data.actuator_force)  # cables first, then bars
    cables = robots.cable_actuators(p)
    order = [*cables, *(i for i in range(len(qm)) if i not in cables)]
    sim_t = np.empty(len(qm))
    sim_t[order] = axial  # in the order of q
    return {
        "q": q,
        "pos": math.hypot(err[0], err[1]),
        "ang": abs(float(err[2])),
        "sag": math.hypot(*(e_m.pose[:2] - free[:2])),
        "sag_ang": abs(float(e_m.pose[2] - free[2])),
        "ten": float(min(axial[: len(cables)], default=math.nan)),
        "terr": float(np.abs(sim_t - e_m.actuator_tensions).max()),
    }


def format_report(r: GravityReport, params_name: str, payload: float, load: Load) -> str:
    """The report as text (mm and degrees)."""
    lines = [
        f"gravity validation: params {params_name}, payload {payload:g} kg, "
        f"gravity {list(load.gravity)} m/s^2, force {list(load.force)} N, "
        f"torque {load.torque:g} N m, tissue {load.tissue_stiffness:g} N/m",
        f"  compared {len(r.q)}, skipped (inadmissible under the load) {len(r.skipped)}, "
        f"failed {len(r.failures)}",
    ]
    if len(r.q):
        lines += [
            f"  position error  max {r.position_error.max() * 1e3:.6f} mm  mean "
            f"{r.position_error.mean() * 1e3:.6f} mm  (bound {BOUNDS['position_m'] * 1e3:g} mm)",
            f"  angle error     max {np.degrees(r.angle_error.max()):.7f} deg  mean "
            f"{np.degrees(r.angle_error.mean()):.7f} deg  "
            f"(bound {np.degrees(BOUNDS['angle_rad']):g} deg)",
            f"  what the gravity-free model misses: sag max {r.sag.max() * 1e3:.3f} mm, mean "
            f"{r.sag.mean() * 1e3:.3f} mm; angle max {np.degrees(r.sag_angle.max()):.4f} deg",
            f"  actuator forces vs -dV/dq: max {r.model_tension_error.max():.4f} N; "
            f"min cable tension {r.min_cable_tension.min():.3f} N",
        ]
    for s in r.skipped[:5]:
        lines.append(f"    skipped {s}")
    for f in r.failures[:10]:
        lines.append(f"    FAILED {f}")
    lines.append("PASS" if r.passed() else "FAIL")
    return "\n".join(lines)

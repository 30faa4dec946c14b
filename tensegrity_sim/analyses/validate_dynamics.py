"""Dynamic validation of the plant: MuJoCo against the independent model
``controllers.model.dynamics``.

At each configuration the plant is reset to the analytic equilibrium and settled; then

* MuJoCo's own linearisation (``mujoco.mjd_transitionFD``, continuous s = log(lambda) / dt)
  and the model's eigenvalues must agree on every mode with |s| < 100 1/s within 2 %
  (relative, matched one to one);
* a set-point step of each actuator must give the same pose transient (x, y, phi for 2 s),
  MuJoCo (``Plant.command``/``Plant.step``) against the linear model, within 2 % of the
  transient's peak, channel by channel.

Both comparisons run the generated model with its integration step refined (``refine`` times
smaller ``opt.timestep``, and 4 times smaller again for the first 50 ms of a transient, while
the servos ring; nothing else changes, the constraints' solref included). At the
model's own step MuJoCo's time discretisation alone moves the eigenvalues by about
0.8 |s| dt (first order in dt: 2 % for the -50 1/s mode of Table 1 at 0.5 ms), which is the
integrator's error, not the model's; those figures are reported too ("at the model's step").

The steps are 1 mm, smaller where the linear model predicts that 1 mm would drive a servo out
of its force range (a cable pulling less than kp x 1 mm = 100 N goes slack in the servo's
transient), and of the sign that leaves the most room. Configurations whose static servo loads
already lie outside the force ranges (a saturated servo is no spring) are not linearisable and
are skipped, counted in the report.

MuJoCo's side (its spectrum, rest, step transients) is ``tensegrity_sim.analyses
.plant_dynamics``; the report and its bounds are ``tensegrity_sim.analyses.dynamics_report``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import numpy as np

from controllers.errors import ConfigError, SimulationError
from controllers.model import dynamics, stack_statics
from controllers.model.kinematics import sample_admissible
from controllers.model.linear import LinearModel, StepResponse
from controllers.model.params import Params
from controllers.model.stack import Robot, Stack, as_stack
from controllers.model.stack_names import stage_names
from tensegrity_sim.analyses.dynamics_report import (
    BOUNDS,
    CHANNELS,
    DynamicsReport,
    DynamicsSample,
)
from tensegrity_sim.analyses.plant_dynamics import (
    compare_spectra,
    mujoco_eigenvalues,
    settle,
    step_error,
    step_transient,
)
from tensegrity_sim.io.progress import Progress
from tensegrity_sim.plant.mjcf import ModelOptions
from tensegrity_sim.plant.plant import Plant
from tensegrity_sim.plant.stack_plant import make_plant

__all__ = [
    "BOUNDS",
    "DynamicsReport",
    "DynamicsSample",
    "configurations",
    "format_report",
    "gains_of",
    "validate_dynamics",
]

STEP = 1e-3  # nominal set-point step [m]
# MuJoCo integrates a transient's first plant_dynamics.FAST_WINDOW, while the servos ring,
# FAST_REFINE times finer still than the refined step.
FAST_REFINE = 4


def gains_of(options: ModelOptions) -> dynamics.ServoGains:
    """The servo gains a plant built with these options uses."""
    return dynamics.ServoGains(
        kp_bar=options.kp_bar,
        kp_cable=options.kp_cable,
        kv_bar=options.kv_bar,
        kv_cable=options.kv_cable,
    )


def _force_range(options: ModelOptions, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Each actuator's servo force range [N] (a bar pushes and pulls, a cable only pulls)."""
    fb, fc = options.bar_force_max, options.cable_force_max
    cab = [s.is_cables for s in as_stack(robot).stages for _ in (1, 2)]
    return (np.array([-fc if c else -fb for c in cab]),
            np.array([0.0 if c else fb for c in cab]))  # fmt: skip


def _unit_steps(lin: LinearModel, duration: float, dt: float):
    """The linear model's response to a STEP of each actuator, sampled every dt."""
    out = []
    nu = len(lin.u0)
    for i in range(nu):
        du = np.zeros(nu)
        du[i] = STEP
        out.append(lin.step(du, duration, dt))
    return out


def _amplitude(lin: LinearModel, r: StepResponse, lo, hi) -> float:
    """Signed step [m]: STEP, or less if the linear model's servo forces would use more than
    half of the room to their range; of the sign that leaves the most room."""
    g = r.force - lin.force0  # force change per STEP (the response is linear in the step)
    best = 0.0
    for sign in (1.0, -1.0):
        with np.errstate(divide="ignore"):
            room_hi = np.where(sign * g > 0, (hi - lin.force0) / (sign * g), np.inf)
            room_lo = np.where(sign * g < 0, (lin.force0 - lo) / (-sign * g), np.inf)
        a = sign * min(1.0, 0.5 * float(min(room_hi.min(), room_lo.min())))
        if abs(a) > abs(best):
            best = a
    return best * STEP


def _sample(
    plant: Plant,
    q: np.ndarray,
    lin: LinearModel,
    refine: int,
    duration: float,
    sample_dt: float,
    lo: np.ndarray,
    hi: np.ndarray,
) -> DynamicsSample:
    dt = plant.timestep
    plant.reset(q)
    rest = settle(plant)
    state = plant.get_state()
    u0 = plant.data.ctrl.copy()
    a, b, err = compare_spectra(lin.eigenvalues(), mujoco_eigenvalues(plant, dt / refine))
    s_own = mujoco_eigenvalues(plant, dt)  # the same model modes, at the model's own step
    b0 = s_own[dynamics.match_modes(a, s_own)[0]]
    err0 = np.abs(a - b0) / np.abs(b0)
    sub = 10  # the linear model's force prediction is resolved 10x finer than the samples
    unit = _unit_steps(lin, duration, sample_dt / sub)
    amps = np.array([_amplitude(lin, r, lo, hi) for r in unit])
    nu = len(u0)
    errs, errs0, peaks = np.zeros((nu, 3)), np.zeros((nu, 3)), np.zeros((nu, 3))
    half = np.full((nu, 3), np.nan)
    margin = math.inf
    failure = ""
    try:
        for i in range(nu):
            du = np.zeros(nu)
            du[i] = amps[i]
            y_lin = amps[i] / STEP * unit[i].pose[sub::sub]
            y0, _ = step_transient(plant, state, u0, du, duration, sample_dt, (dt, dt))
            errs0[i], _ = step_error(y0, y_lin)
            fine = (dt / (FAST_REFINE * refine), dt / refine)
            y, f = step_transient(plant, state, u0, du, duration, sample_dt, fine)
            errs[i], peaks[i] = step_error(y, y_lin)
            margin = min(margin, float(np.min(np.minimum(f - lo, hi - f))))
            if errs[i].max() > BOUNDS["step_rel"]:  # diagnose: does the error scale with du?
                y, _ = step_transient(plant, state, u0, du / 2, duration, sample_dt, fine)
                half[i], _ = step_error(y, y_lin / 2)
    except SimulationError as e:
        failure = f"simulation: {e}"
    if not failure and margin <= 0.0:
        failure = f"a servo force reached its range (margin {margin:.3g} N): not linear"
    return DynamicsSample(
        q=np.asarray(q, dtype=float),
        eigenvalues_model=a,
        eigenvalues_mujoco=b,
        eigen_errors=err,
        eigenvalues_mujoco_model_step=b0,
        eigen_errors_model_step=err0,
        step_amplitudes=amps,
        step_errors=errs,
        step_errors_model_step=errs0,
        step_peaks=peaks,
        step_errors_half=half,
        force_margin=margin,
        rest_velocity=rest,
        failure=failure,
    )


def configurations(
    params: Robot,
    samples: int,
    seed: int,
    options: ModelOptions,
    skipped: list[tuple[np.ndarray, str]] | None = None,
) -> Iterator[tuple[np.ndarray, LinearModel]]:
    """The configurations ``validate_dynamics`` compares, with their linear models.

    Configurations come from ``sample_admissible`` (a stack's: ``stack_statics``'s; 1 mm from
    every bound, seeded); those whose static servo loads lie outside the servos' force ranges
    are skipped (appended to ``skipped`` with the reason), and drawing goes on until
    ``samples`` are given.
    """
    gains = gains_of(options)
    lo, hi = _force_range(options, params)
    draw = stack_statics.sample_admissible if isinstance(params, Stack) else sample_admissible
    rng = np.random.default_rng(seed)
    n = 0
    while n < samples:
        for q in draw(params, samples, rng, margin=1e-3):
            if n == samples:
                break
            lin = dynamics.linearize(q, params, gains=gains)
            f0 = lin.force0
            if np.any(f0 <= lo) or np.any(f0 >= hi):
                if skipped is not None:
                    skipped.append((q, f"static servo loads {np.round(f0, 2).tolist()} N "
                                       "outside the force ranges"))  # fmt: skip
                continue
            n += 1
            yield q, lin


def validate_dynamics(
    params: Robot | None = None,
    samples: int = 30,
    seed: int = 0,
    options: ModelOptions | None = None,
    *,
    refine: int = 10,
    duration: float = 2.0,
    sample_dt: float = 1e-3,
    progress: bool | None = None,
) -> DynamicsReport:
    """Compare the plant's small motions with ``controllers.model.dynamics`` at random poses.

    Configurations come from ``sample_admissible`` (1 mm from every bound); those whose static
    servo loads lie outside the servos' force ranges are skipped and counted, and drawing goes
    on until ``samples`` configurations are compared.

    Args:
        params: The robot: ``Params`` (Table 1 by default) or a ``Stack`` (the model is
            ``controllers.model.dynamics`` for either).
        samples: Configurations compared.
        seed: Seed of the configurations.
        options: Model options (gravity must be off: the model has none).
        refine: The compared runs use the model's time step divided by this.
        duration: Length of each step transient [s].
        sample_dt: Sample interval of the transients [s] (a multiple of the steps).
        progress: Show a progress bar (default: when stderr is a terminal).
    """
    p = params or Params()
    o = options or ModelOptions()
    if o.gravity:
        raise ConfigError("validate --dynamics: gravity must be off (the model has none)")
    if refine < 1:
        raise ConfigError(f"refine = {refine!r} is out of range: allowed an integer >= 1")
    for step in (o.timestep, o.timestep / refine, o.timestep / (FAST_REFINE * refine)):
        if abs(sample_dt / step - round(sample_dt / step)) > 1e-9 or sample_dt < step:
            raise ConfigError(
                f"sample_dt = {sample_dt!r} s: must be a multiple of the time step {step:g} s"
            )
    t_start = time.perf_counter()
    plant = make_plant(p, o)
    m = plant.model
    if m.dof_armature.any() or m.dof_frictionloss.any():
        raise ConfigError("the model has armature or friction loss, which the model lacks")
    lo, hi = _force_range(o, p)
    out: list[DynamicsSample] = []
    skipped: list[tuple[np.ndarray, str]] = []
    with Progress(samples, "validate --dynamics", enabled=progress) as bar:
        for q, lin in configurations(p, samples, seed, o, skipped):
            out.append(_sample(plant, q, lin, refine, duration, sample_dt, lo, hi))
            worst = max(float(s.eigen_errors.max()) for s in out)
            bar.update(len(out), f"max eigen err {100 * worst:.3f} %")
    return DynamicsReport(
        params=p,
        samples=out,
        skipped=skipped,
        timestep=float(m.opt.timestep),
        refined_timestep=float(m.opt.timestep) / refine,
        duration=duration,
        sample_dt=sample_dt,
        seed=seed,
        wall_time=time.perf_counter() - t_start,
    )


def _actuators(robot: Robot) -> tuple[str, ...]:
    return tuple(a for nm in stage_names(robot) for a in nm.actuators)


def format_report(r: DynamicsReport, label: str = "Table 1") -> str:
    """Human-readable summary (errors in %, times in s)."""
    s = r.summary()

    def pct(d):
        return (
            "n/a"
            if d["max"] is None
            else f"max {100 * d['max']:.3f} %  mean {100 * d['mean']:.3f} %"
        )

    lines = [
        f"dynamic validation: {s['samples']} configurations, seed {r.seed}, params {label} "
        f"({s['skipped']} drawn configurations skipped: static servo loads out of range)",
        f"  eigenvalues |s| < {BOUNDS['s_max']:g} 1/s, {s['modes_compared']} modes, at the "
        f"refined step {r.refined_timestep * 1e3:g} ms: {pct(s['eigen_error'])} "
        f"(bound {100 * BOUNDS['eigenvalue_rel']:g} %)",
        f"  step transients ({r.duration:g} s, x/y/phi vs peak), refined step: "
        f"{pct(s['step_error'])} (bound {100 * BOUNDS['step_rel']:g} %)",
        f"  at the model's own step {r.timestep * 1e3:g} ms (MuJoCo's integration error "
        f"included, not bounded): eigenvalues {pct(s['eigen_error_model_step'])}; "
        f"steps {pct(s['step_error_model_step'])}",
        f"  failures: {s['failures']}",
    ]
    lines += [f"    q = {np.round(x.q * 1e3, 2).tolist()} mm: {x.failure}"
              for x in r.samples if x.failure][:10]  # fmt: skip
    for x in r.samples:
        for i in np.flatnonzero(~np.isnan(x.step_errors_half[:, 0])):
            j = int(np.argmax(x.step_errors[i]))
            lines.append(
                f"  step bound missed: q = {np.round(x.q * 1e3, 2).tolist()} mm, actuator "
                f"{_actuators(r.params)[i]}, {CHANNELS[j]}: "
                f"{100 * x.step_errors[i, j]:.3f} % at {x.step_amplitudes[i] * 1e3:.3f} mm, "
                f"{100 * x.step_errors_half[i, j]:.3f} % at half the step "
                "(an error that halves with the step is the plant's nonlinearity)"
            )
    lines.append(f"  wall time {r.wall_time:.1f} s")
    lines.append("PASS" if r.passed() else "FAIL")
    return "\n".join(lines)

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
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import mujoco
import numpy as np

from controllers.errors import ConfigError, SimulationError
from controllers.model import dynamics
from controllers.model.kinematics import sample_admissible
from controllers.model.linear import LinearModel, StepResponse
from controllers.model.params import Params
from tensegrity_sim.io.progress import Progress
from tensegrity_sim.plant.mjcf import ModelOptions
from tensegrity_sim.plant.plant import Plant

__all__ = [
    "BOUNDS",
    "DynamicsReport",
    "DynamicsSample",
    "compare_spectra",
    "format_report",
    "gains_of",
    "mujoco_eigenvalues",
    "validate_dynamics",
]

# Pass bounds (issue "Dynamics", item 2).
BOUNDS = {"s_max": 100.0, "eigenvalue_rel": 0.02, "step_rel": 0.02}
STEP = 1e-3  # nominal set-point step [m]
# The servos' modes (|s| up to ~3000 1/s) ring for a few ms after a step: MuJoCo integrates
# that start FAST_REFINE times finer still.
FAST_WINDOW = 0.05  # [s]
FAST_REFINE = 4
_CHANNELS = ("x", "y", "phi")


class DynamicsSample(NamedTuple):
    """One configuration's comparison.

    Attributes:
        q: Configuration [m], shape (4,).
        eigenvalues_model: Compared modes of the model [1/s], shape (k,).
        eigenvalues_mujoco: The matching MuJoCo modes at the refined step [1/s], shape (k,).
        eigen_errors: |s_model - s_mujoco| / |s_mujoco|, shape (k,).
        eigenvalues_mujoco_model_step: The matching MuJoCo modes at the model's own step.
        eigen_errors_model_step: Their relative errors, shape (k,).
        step_amplitudes: Set-point step of each actuator [m], shape (4,).
        step_errors: max_t |y_mujoco - y_model| / max_t |y_mujoco| per actuator (rows) and pose
            channel x, y, phi (columns), at the refined step, shape (4, 3).
        step_errors_model_step: The same at the model's own step, shape (4, 3).
        step_peaks: max_t |y_mujoco| ([m], [m], [rad]), shape (4, 3).
        step_errors_half: For an actuator whose step missed the bound, the errors of the same
            comparison at half the step (NaN for the others), shape (4, 3): an error that
            halves with the step is the plant's nonlinearity, which no linear model has.
        force_margin: Smallest distance of a servo force to its range during MuJoCo's
            transients [N] (sampled every ``sample_dt``).
        rest_velocity: max |qvel| when linearised (the rest check) [m/s or rad/s].
        failure: What went wrong (simulation error, slack or saturated servo), or "".
    """

    q: np.ndarray
    eigenvalues_model: np.ndarray
    eigenvalues_mujoco: np.ndarray
    eigen_errors: np.ndarray
    eigenvalues_mujoco_model_step: np.ndarray
    eigen_errors_model_step: np.ndarray
    step_amplitudes: np.ndarray
    step_errors: np.ndarray
    step_errors_model_step: np.ndarray
    step_peaks: np.ndarray
    step_errors_half: np.ndarray
    force_margin: float
    rest_velocity: float
    failure: str

    def passed(self) -> bool:
        """Every compared mode and every step channel within its bound, no failure."""
        return (
            not self.failure
            and len(self.eigen_errors) > 0
            and float(self.eigen_errors.max()) <= BOUNDS["eigenvalue_rel"]
            and float(self.step_errors.max()) <= BOUNDS["step_rel"]
        )


class DynamicsReport(NamedTuple):
    """Outcome of ``validate_dynamics``.

    Attributes:
        params: Robot parameters.
        samples: One entry per compared configuration.
        skipped: Configurations drawn but not linearisable (static servo loads out of range),
            as (q [m], reason).
        timestep: The model's integration step [s].
        refined_timestep: The step of the compared runs [s].
        duration: Length of each step transient [s].
        sample_dt: Sample interval of the transients [s].
        seed: Seed of the configurations.
        wall_time: Time taken [s].
    """

    params: Params
    samples: list[DynamicsSample]
    skipped: list[tuple[np.ndarray, str]]
    timestep: float
    refined_timestep: float
    duration: float
    sample_dt: float
    seed: int
    wall_time: float

    def passed(self) -> bool:
        """At least one sample, and every sample passed."""
        return len(self.samples) > 0 and all(s.passed() for s in self.samples)

    def summary(self) -> dict:
        """Max and mean errors over the samples (fractions, not %)."""
        ok = [s for s in self.samples if not s.failure]

        def stats(key, finite=False):
            v = np.concatenate([np.ravel(getattr(s, key)) for s in ok]) if ok else np.zeros(0)
            v = v[np.isfinite(v)] if finite else v
            return {"max": float(v.max()) if v.size else None,
                    "mean": float(v.mean()) if v.size else None}  # fmt: skip

        return {
            "samples": len(self.samples),
            "passed": sum(s.passed() for s in self.samples),
            "failures": sum(bool(s.failure) for s in self.samples),
            "skipped": len(self.skipped),
            "modes_compared": int(sum(len(s.eigen_errors) for s in ok)),
            "eigen_error": stats("eigen_errors"),
            "eigen_error_model_step": stats("eigen_errors_model_step"),
            "step_error": stats("step_errors"),
            "step_error_model_step": stats("step_errors_model_step"),
            "step_bound_missed": int(sum(np.sum(~np.isnan(s.step_errors_half[:, 0])) for s in ok)),
            "step_error_at_half_step": stats("step_errors_half", finite=True),
        }

    def to_json(self) -> dict:
        """The report as JSON-ready data, SI units ([m], [1/s], fractions)."""

        def pairs(s):
            return [[float(v.real), float(v.imag)] for v in s]

        return {
            "kind": "dynamic validation",
            "params": self.params.to_dict(),
            "bounds": dict(BOUNDS),
            "timestep_s": self.timestep,
            "refined_timestep_s": self.refined_timestep,
            "step_duration_s": self.duration,
            "sample_dt_s": self.sample_dt,
            "seed": self.seed,
            "wall_time_s": self.wall_time,
            "passed": self.passed(),
            "summary": self.summary(),
            "skipped": [{"q": q.tolist(), "reason": r} for q, r in self.skipped],
            "configurations": [
                {
                    "q": s.q.tolist(),
                    "passed": s.passed(),
                    "failure": s.failure,
                    "eigenvalues_model": pairs(s.eigenvalues_model),
                    "eigenvalues_mujoco": pairs(s.eigenvalues_mujoco),
                    "eigen_errors": s.eigen_errors.tolist(),
                    "eigenvalues_mujoco_model_step": pairs(s.eigenvalues_mujoco_model_step),
                    "eigen_errors_model_step": s.eigen_errors_model_step.tolist(),
                    "step_amplitudes": s.step_amplitudes.tolist(),
                    "step_channels": list(_CHANNELS),
                    "step_errors": s.step_errors.tolist(),
                    "step_errors_model_step": s.step_errors_model_step.tolist(),
                    "step_peaks": s.step_peaks.tolist(),
                    "step_errors_half": [
                        [None if math.isnan(v) else v for v in row]
                        for row in s.step_errors_half.tolist()
                    ],
                    "force_margin_N": s.force_margin if math.isfinite(s.force_margin) else None,
                    "rest_velocity": s.rest_velocity,
                }
                for s in self.samples
            ],
        }


def gains_of(options: ModelOptions) -> dynamics.ServoGains:
    """The servo gains a plant built with these options uses."""
    return dynamics.ServoGains(
        kp_bar=options.kp_bar,
        kp_cable=options.kp_cable,
        kv_bar=options.kv_bar,
        kv_cable=options.kv_cable,
    )


def _force_range(options: ModelOptions) -> tuple[np.ndarray, np.ndarray]:
    fb, fc = options.bar_force_max, options.cable_force_max
    return np.array([-fb, -fb, -fc, -fc]), np.array([fb, fb, 0.0, 0.0])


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
    s_model: np.ndarray, s_mujoco: np.ndarray, s_max: float = BOUNDS["s_max"]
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


def _settle(plant: Plant, *, tol: float = 1e-6, max_time: float = 10.0) -> float:
    """Step until max |qvel| < tol (at least 2 s, at most max_time); return max |qvel|."""
    chunk = max(1, round(0.5 / plant.timestep))
    t0 = plant.time
    while True:
        plant.step(chunk)
        v = float(np.abs(plant.data.qvel).max())
        if (plant.time - t0 >= 2.0 and v < tol) or plant.time - t0 >= max_time:
            return v


def _unit_steps(lin: LinearModel, duration: float, dt: float):
    """The linear model's response to a STEP of each actuator, sampled every dt."""
    out = []
    for i in range(4):
        du = np.zeros(4)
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


def _mujoco_step(
    plant: Plant,
    state: np.ndarray,
    u0: np.ndarray,
    du: np.ndarray,
    duration: float,
    sample_dt: float,
    steps: tuple[float, float],
):
    """Pose deviations and servo forces after a set-point step, sampled every sample_dt.

    steps: (time step during the first FAST_WINDOW, time step afterwards) [s]; the model's
    own step is restored afterwards.
    """
    own = plant.model.opt.timestep
    plant.set_state(state)
    pose0 = plant.pose()
    plant.command(u0 + du)
    n = round(duration / sample_dt)
    poses = np.empty((n, 3))
    forces = np.empty((n, 4))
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


def _step_error(y_mj: np.ndarray, y_lin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    peak = np.abs(y_mj).max(axis=0)
    return np.abs(y_mj - y_lin).max(axis=0) / peak, peak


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
    rest = _settle(plant)
    state = plant.get_state()
    u0 = plant.data.ctrl.copy()
    a, b, err = compare_spectra(lin.eigenvalues(), mujoco_eigenvalues(plant, dt / refine))
    s_own = mujoco_eigenvalues(plant, dt)  # the same model modes, at the model's own step
    b0 = s_own[dynamics.match_modes(a, s_own)[0]]
    err0 = np.abs(a - b0) / np.abs(b0)
    sub = 10  # the linear model's force prediction is resolved 10x finer than the samples
    unit = _unit_steps(lin, duration, sample_dt / sub)
    amps = np.array([_amplitude(lin, r, lo, hi) for r in unit])
    errs, errs0, peaks = np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((4, 3))
    half = np.full((4, 3), np.nan)
    margin = math.inf
    failure = ""
    try:
        for i in range(4):
            du = np.zeros(4)
            du[i] = amps[i]
            y_lin = amps[i] / STEP * unit[i].pose[sub::sub]
            y0, _ = _mujoco_step(plant, state, u0, du, duration, sample_dt, (dt, dt))
            errs0[i], _ = _step_error(y0, y_lin)
            fine = (dt / (FAST_REFINE * refine), dt / refine)
            y, f = _mujoco_step(plant, state, u0, du, duration, sample_dt, fine)
            errs[i], peaks[i] = _step_error(y, y_lin)
            margin = min(margin, float(np.min(np.minimum(f - lo, hi - f))))
            if errs[i].max() > BOUNDS["step_rel"]:  # diagnose: does the error scale with du?
                y, _ = _mujoco_step(plant, state, u0, du / 2, duration, sample_dt, fine)
                half[i], _ = _step_error(y, y_lin / 2)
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


def validate_dynamics(
    params: Params | None = None,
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
        params: Robot parameters (Table 1 by default).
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
    plant = Plant(p, o)
    m = plant.model
    if m.dof_armature.any() or m.dof_frictionloss.any():
        raise ConfigError("the model has armature or friction loss, which the model lacks")
    gains = gains_of(o)
    lo, hi = _force_range(o)
    rng = np.random.default_rng(seed)
    out: list[DynamicsSample] = []
    skipped: list[tuple[np.ndarray, str]] = []
    with Progress(samples, "validate --dynamics", enabled=progress) as bar:
        while len(out) < samples:
            for q in sample_admissible(p, samples, rng, margin=1e-3):
                if len(out) == samples:
                    break
                lin = dynamics.linearize(q, p, gains=gains)
                f0 = lin.force0
                if np.any(f0 <= lo) or np.any(f0 >= hi):
                    skipped.append((q, f"static servo loads {np.round(f0, 2).tolist()} N "
                                       "outside the force ranges"))  # fmt: skip
                    continue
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
                f"{('b1', 'b2', 'c1', 'c2')[i]}, {_CHANNELS[j]}: "
                f"{100 * x.step_errors[i, j]:.3f} % at {x.step_amplitudes[i] * 1e3:.3f} mm, "
                f"{100 * x.step_errors_half[i, j]:.3f} % at half the step "
                "(an error that halves with the step is the plant's nonlinearity)"
            )
    lines.append(f"  wall time {r.wall_time:.1f} s")
    lines.append("PASS" if r.passed() else "FAIL")
    return "\n".join(lines)

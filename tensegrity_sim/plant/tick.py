"""One control tick of a scenario's closed loop: the only definition of a tick.

``run`` (``loop.simulate``), ``bench`` and learning environments (Gymnasium, dm_env) drive the
plant through ``ClosedLoop``: ``observe()`` measures the state at t (``Plant.read``) and forms
the feedback and the reference, the caller computes qdot (a controller, or an agent's
action), ``step(qdot)`` integrates and clips the command, applies it and advances the physics
to t + dt (``Plant.command``, ``Plant.advance``). The controller stays outside, so an
environment's step is one loop tick, not a second loop.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from controllers.errors import TensegrityError
from controllers.model.kinematics import forward_terms
from controllers.model.params import Params
from tensegrity_sim.config.path import Reference
from tensegrity_sim.plant.mjcf import ModelOptions
from tensegrity_sim.plant.plant import Reading
from tensegrity_sim.plant.runlog import COLUMNS, N_LOGGED
from tensegrity_sim.plant.stack_plant import make_plant
from tensegrity_sim.plant.tracker import Tracker

if TYPE_CHECKING:
    import mujoco

    from tensegrity_sim.config.scenario import Scenario

__all__ = ["ClosedLoop", "Observation", "TickBuffer", "TickRecord"]

# Builds the per-tick NamedTuples without their Python-level __new__ (a frame less each); the
# fields are passed in their declared order.
_new = tuple.__new__


def _clip(
    cmd: list[float], lo: tuple[float, ...], hi: tuple[float, ...]
) -> tuple[list[float], list[float]]:
    """Clip set-points [m] into [lo, hi] in place -> (cmd, sat: 1.0 where clipped)."""
    sat = [0.0, 0.0, 0.0, 0.0]
    for j in range(4):
        c = cmd[j]
        if c < lo[j]:
            cmd[j], sat[j] = lo[j], 1.0
        elif c > hi[j]:
            cmd[j], sat[j] = hi[j], 1.0
    return cmd, sat


class Observation(NamedTuple):
    """What the controller sees at time t (``ClosedLoop.observe``).

    Attributes:
        reading: The plant's reading at t (time, measured q, true pose).
        feedback: The pose fed back, x ([m], [m], [rad]): ``joint`` feedback is
            forward(measured q), ``pose`` feedback the true pose plus the seeded noise,
            ``feedback.latency`` old (``tensegrity_sim.plant.tracker.Tracker``).
        ref: The path's reference at t (x*, xdot*, R0*, phi*): what the run is measured
            against (logged).
        target: What the controller tracks: ``ref`` itself, or with ``reference.blend`` > 0
            the corner-blended path (``RcmPath.target``).
    """

    reading: Reading
    feedback: tuple[float, float, float]
    ref: Reference
    target: Reference


class TickRecord(NamedTuple):
    """One control tick (``ClosedLoop.step``): the observation and what was done about it.

    Attributes:
        obs: The observation at t that qdot answers.
        qdot: Commanded actuator velocities [m/s], 4 floats, as given.
        cmd: Set-points applied from t on: the previous ones + qdot dt, clipped to the joint
            limits [m], 4 floats.
        sat: 1.0 for each set-point the clip changed, else 0.0.
        actuator_force: Servo forces [N] of the state at t under cmd (order b1, b2, c1, c2);
            zeros when the tick did not advance (non-finite command).
        error: Why the run must stop after this tick (a MuJoCo warning, a non-finite state or
            command, a branch flip), or None.
    """

    obs: Observation
    qdot: Sequence[float]
    cmd: list[float]
    sat: list[float]
    actuator_force: list[float]
    error: str | None


class ClosedLoop:
    """The closed loop of a scenario without its controller: a stateful stepper.

    Per tick: ``observe()`` (measure at t: mj_step1, feedback, reference), then
    ``step(qdot)``: cmd += qdot dt clipped to the joint box (a clipped set-point is
    saturation; qdot clamped first to ``drive.velocity_limit`` when set), command, advance
    ``substeps`` physics steps, check. With ``drive.model = "ramp"`` the set-point starts the
    period at that same cmd and moves on at qdot, cmd + qdot (t - t_k), every physics step
    (MuJoCo integrates it: ``plant.mjcf.ModelOptions.drive``); with ``"hold"`` it stays. A
    diverged tick returns its record with ``error`` set instead of raising, so the caller can
    log it; the loop must then be reset.

    Args:
        scenario: Supplies the robot, time step, gravity, control rate, path, feedback kind and
            noise, and the noise seed.
        log: Log every tick into ``self.log`` (room for ``ticks`` ticks after each reset).
        log_rows: Room for this many ticks only (a caller that streams the log empties it,
            ``log.rows = 0``, when full); None: ``ticks``.

    Attributes:
        plant: The plant (built unchecked: ``step`` checks every tick itself).
        substeps: Physics steps per tick.
        dt: Control period [s].
        ticks: Control ticks of the scenario's duration (t = 0 included): a run's rows.
        log: The ticks since the last reset, or None when not logging.
    """

    __slots__ = ("_L", "_box", "_cmd", "_delay", "_fb_pose", "_hi", "_lo", "_lp", "_obs",
                 "_ramp", "_reference", "_rng", "_sig_a", "_sig_p", "_target", "_tracker",
                 "_vmax", "dt", "log", "plant", "substeps", "ticks")  # fmt: skip

    def __init__(self, scenario: Scenario, *, log: bool = False,
                 log_rows: int | None = None) -> None:  # fmt: skip
        sim, drv = scenario.sim, scenario.drive
        p = scenario.params
        opt = ModelOptions.of(sim, scenario.physics, drive=drv.model,
                              bar_force_max=drv.bar_force_limit,
                              cable_force_max=drv.cable_force_limit)  # fmt: skip
        self.plant = make_plant(p, opt, check_every_step=False, mass=scenario.mass_model(),
                                load=scenario.load() if scenario.has_load() else None)  # fmt: skip
        self._ramp, self._vmax = drv.model == "ramp", drv.velocity_limit
        self.substeps = sim.substeps
        self.dt = self.substeps * self.plant.timestep
        self.ticks = math.floor(scenario.duration / self.dt + 1e-9) + 1
        self._reference = scenario.path.reference
        # the blended reference the controller tracks, or None: the path's own
        self._target = scenario.path.target if scenario.path.blend else None
        # the joint feedback's closed form (a stack's loop, stack_tick, has its own)
        self._L, self._lp = (p.L, p.lp) if isinstance(p, Params) else (0.0, 0.0)
        self._lo, self._hi = tuple(p.q_min), tuple(p.q_max)
        self._box = (*self._lo, *self._hi)
        f = scenario.feedback
        self._fb_pose = f.kind == "pose"
        self._sig_p, self._sig_a = f.noise_position, f.noise_angle
        self._rng = np.random.default_rng(scenario.seed)
        self._delay = f.latency_ticks(sim.control_rate)
        self._tracker = Tracker(self._delay, self._sig_p, self._sig_a, self._rng)
        self._cmd = self.plant.commanded()
        self._obs: Observation | None = None
        rows = self.ticks if log_rows is None else min(self.ticks, log_rows)
        self.log = TickBuffer(rows, self.plant.model) if log else None

    def reset(self, q0: Sequence[float], seed: int | None = None) -> Observation:
        """Assemble the plant at rest at q0 (servos preloaded), clear the log, observe t = 0.

        Args:
            q0: Actuator lengths [m], 4 floats.
            seed: Reseeds the feedback noise; None continues the current generator (seeded
                with the scenario's seed on construction).

        Raises:
            InadmissibleError: if q0 violates a joint limit, spring range or taut cable.
        """
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        # an empty delay line for the new episode
        self._tracker = Tracker(self._delay, self._sig_p, self._sig_a, self._rng)
        self.plant.reset(np.asarray(q0, dtype=float))
        self._cmd = self.plant.commanded()
        self._obs = None
        if self.log is not None:
            self.log.rows = 0
        return self.observe()

    @property
    def cmd(self) -> list[float]:
        """The set-points in force [m], 4 floats (a copy)."""
        return list(self._cmd)

    def observe(self) -> Observation:
        """The observation at the current time t (measured once per tick: the same object
        until ``step``, so the noise is drawn once)."""
        obs = self._obs
        if obs is None:
            r = self.plant.read()
            if self._fb_pose:  # the tracker: seeded noise, delayed by the latency
                fb = self._tracker.measure(r.pose)
            else:
                fb = forward_terms(*r.q, self._L, self._lp, math)
            ref = self._reference(r.t)
            tgt = ref if self._target is None else self._target(r.t)
            obs = self._obs = _new(Observation, (r, fb, ref, tgt))
        return obs

    def step(self, qdot: Sequence[float]) -> TickRecord:
        """Apply qdot over one tick: from the observation at t to the state at t + dt.

        Args:
            qdot: Actuator velocities [m/s], 4 floats (a controller's output or an action).

        Returns:
            The tick's record (logged when logging); ``error`` set means the plant diverged
            (or the command was not finite, then nothing was applied) and the loop must be
            reset.

        Raises:
            TensegrityError: when logging, on more than ``ticks`` ticks since the reset.
        """
        obs = self._obs or self.observe()  # an Observation is a non-empty tuple
        self._obs = None
        dt = self.dt
        p0, p1, p2, p3 = self._cmd
        v0, v1, v2, v3 = qdot if self._vmax is None else self._limited(qdot)
        c0, c1, c2, c3 = p0 + v0 * dt, p1 + v1 * dt, p2 + v2 * dt, p3 + v3 * dt
        l0, l1, l2, l3, h0, h1, h2, h3 = self._box
        if l0 <= c0 <= h0 and l1 <= c1 <= h1 and l2 <= c2 <= h2 and l3 <= c3 <= h3:
            cmd, sat, finite = [c0, c1, c2, c3], [0.0, 0.0, 0.0, 0.0], True  # the usual tick
        else:
            cmd, sat = _clip([c0, c1, c2, c3], self._lo, self._hi)
            finite = all(map(math.isfinite, cmd))
        return self._apply(obs, qdot, cmd, sat, finite, (v0, v1, v2, v3) if self._ramp else None)

    def _apply(self, obs: Observation, qdot: Sequence[float], cmd: list[float],
               sat: list[float], finite: bool,
               rate: Sequence[float] | None) -> TickRecord:  # fmt: skip
        """The tick's end, for any robot: the geometry at t logged, the (clipped) set-points
        ``cmd`` [m] commanded (with the ramp drives' ``rate`` [m/s]) and the plant advanced
        over the tick; a non-finite command applies nothing and ends the run."""
        self._cmd = cmd
        plant, log = self.plant, self.log
        if log is not None:
            if log.rows == log.capacity:
                raise TensegrityError(f"{type(self).__name__}: the log holds {log.capacity} "
                                      "ticks; reset")  # fmt: skip
            plant.record(log.geometry_view, log.rows * log.geometry_stride)
        if finite:
            plant.command(cmd, rate)
            force = plant.advance(self.substeps)
            rec = _new(TickRecord, (obs, qdot, cmd, sat, force, plant.failure()))
        else:
            error = f"non-finite command at t = {obs.reading.t:.4f} s: {cmd}"
            rec = _new(TickRecord, (obs, qdot, cmd, sat, [0.0] * len(cmd), error))
        if log is not None:
            log.append(rec)
        return rec

    def _limited(self, qdot: Sequence[float]) -> list[float]:
        """qdot [m/s] clamped to the drives' set-point rate limit (``drive.velocity_limit``)."""
        v = self._vmax
        return [min(max(a, -v), v) for a in qdot]


class TickBuffer:
    """The loop's log while it runs: rows of up to n ticks, preallocated, filled per tick.

    Per tick, ``Plant.record(geometry_view, rows * geometry_stride)`` fills the next row of
    ``geometry`` (the state at t), then ``append`` logs the tick's record.

    Args:
        n: Room for n ticks.
        model: The plant's MuJoCo model (array sizes).

    Attributes:
        geometry: Per tick [qpos..., ten_length...] of the state at t, shape
            (n, nq + ntendon).
        geometry_view: ``geometry`` as a writable byte view.
        geometry_stride: Bytes per row of ``geometry``.
        rows: Ticks appended so far.
        capacity: Room for this many ticks.
    """

    __slots__ = ("_buf", "_mem", "_nq", "_pack", "_row_bytes", "capacity", "geometry",
                 "geometry_stride", "geometry_view", "rows")  # fmt: skip

    def __init__(self, n: int, model: mujoco.MjModel) -> None:
        width = N_LOGGED + model.nu  # a row: the LOGGED columns, then the servo forces
        self._bind(np.zeros((n, width)), np.zeros((n, model.nq + model.ntendon)), model.nq, 0)

    def _bind(self, buf: np.ndarray, geometry: np.ndarray, nq: int, rows: int) -> None:
        """Hold the two arrays and bind the views into them (again after a copy)."""
        self._buf, self.geometry, self._nq, self.rows = buf, geometry, nq, rows
        self.capacity = len(buf)  # read twice a tick: an attribute, not a property
        # struct writes a row of Python floats into the buffer at half the cost of numpy's
        # sequence assignment (the same IEEE doubles)
        self._pack = struct.Struct(f"={buf.shape[1]}d").pack_into
        self._mem = buf.data
        self._row_bytes = buf.shape[1] * buf.itemsize
        self.geometry_view = memoryview(geometry).cast("B")
        self.geometry_stride = geometry.shape[1] * geometry.itemsize

    def __getstate__(self) -> tuple[int, np.ndarray, np.ndarray, int]:
        """For copy and pickle: the room, the rows so far, nq (the views are bound anew)."""
        n = self.rows
        return self.capacity, self._buf[:n].copy(), self.geometry[:n].copy(), self._nq

    def __setstate__(self, state: tuple[int, np.ndarray, np.ndarray, int]) -> None:
        room, buf, geometry, nq = state
        n = len(buf)
        full = np.zeros((room, buf.shape[1])), np.zeros((room, geometry.shape[1]))
        full[0][:n], full[1][:n] = buf, geometry
        self._bind(*full, nq, n)

    def append(self, rec: TickRecord) -> None:
        """Log one tick's record: its fields into the ``LOGGED`` groups, in that order, and
        its servo forces."""
        i = self.rows
        obs = rec.obs
        r, ref = obs.reading, obs.ref
        self._pack(self._mem, i * self._row_bytes, r.t, *r.pose, *ref.x, ref.R0, *obs.feedback,
                   *r.q, *rec.cmd, *rec.qdot, *rec.sat, *rec.actuator_force)  # fmt: skip
        self.rows = i + 1

    def data(self) -> np.ndarray:
        """The time series of the rows so far, shape (rows, len(COLUMNS)): the ``LOGGED``
        columns filled, the ``DERIVED`` ones zero (for the caller to compute)."""
        out = np.zeros((self.rows, len(COLUMNS)))
        out[:, :N_LOGGED] = self._buf[: self.rows, :N_LOGGED]
        return out

    @property
    def actuator_force(self) -> np.ndarray:
        """Servo forces [N] of the rows so far (order b1, b2, c1, c2), shape (rows, nu)."""
        return self._buf[: self.rows, N_LOGGED:]

    @property
    def states(self) -> np.ndarray:
        """Replay states [t, qpos...] of the rows so far, shape (rows, 1 + nq)."""
        n = self.rows
        return np.column_stack([self._buf[:n, COLUMNS.index("t")], self.geometry[:n, : self._nq]])

    @property
    def tendon_lengths(self) -> np.ndarray:
        """Tendon lengths [m] of the rows so far, shape (rows, ntendon)."""
        return self.geometry[: self.rows, self._nq :]

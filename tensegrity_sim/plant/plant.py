"""The MuJoCo plant: the generated model with a small interface that scripts drive.

The plant uses the analytic geometry only to assemble the mechanism at rest in ``reset`` (the
joint values of ``tensegrity_sim.plant.placement``); its equilibria and dynamics come from
MuJoCo alone. What it reads, and where in MuJoCo's arrays, is ``tensegrity_sim.plant.readings``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import mujoco
import numpy as np

from controllers.errors import ConfigError, InadmissibleError, SimulationError
from controllers.model import kinematics, statics
from controllers.model.equilibrium import equilibrium_loaded
from controllers.model.inertia import MassModel
from controllers.model.loads import Load
from controllers.model.params import Params
from tensegrity_sim.plant.compiled import compiled_model
from tensegrity_sim.plant.mjcf import ModelOptions, reference_q, robot_xml
from tensegrity_sim.plant.placement import joints_at, joints_at_z
from tensegrity_sim.plant.readings import AppliedForces, PlantIds, PlantTensions, Reading

__all__ = ["Plant", "PlantIds", "PlantTensions", "Reading"]

_WARNINGS = [w for w in mujoco.mjtWarning.__members__ if w != "mjNWARNING"]
# State saved for replay and restarts: time, positions, velocities, controls, warm start.
STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION

# The per-tick Reading without the NamedTuple's Python-level __new__ (a frame less per tick);
_new = tuple.__new__  # the fields are passed in their declared order


def _flat(a: np.ndarray) -> memoryview:
    """A flat memoryview of a C-contiguous array (indexing it gives Python scalars)."""
    return memoryview(a).cast("B").cast(a.dtype.char)


class Plant:
    """The simulated manipulator.

    Args:
        params: Robot parameters (Table 1 by default).
        options: Numerical settings of the model (time step, servo gains, gravity).
        gravity: Shortcut for ``options.gravity`` (off by default, as in the paper).
        check_every_step: Check warnings and the equilibrium branch after every ``step`` call
            (cheap); when False, call ``check()`` yourself.
        mass: Mass table figures (``controllers.model.inertia.MassModel``; the payload at O_m).
        load: Gravity and tool loads (``controllers.model.loads.Load``); None: none (gravity as
            ``options.gravity``). The constant force and torque are set in ``reset``.
    """

    def __init__(self, params: Params | None = None, options: ModelOptions | None = None, *,
                 gravity: bool | None = None, check_every_step: bool = True,
                 mass: MassModel | None = None, load: Load | None = None) -> None:  # fmt: skip
        self.params = params or Params()
        o = options or ModelOptions()
        if gravity is not None and gravity != o.gravity:
            o = dataclasses.replace(o, gravity=gravity)
        self.options = o
        self.mass = mass
        self.load = load
        self.xml = robot_xml(self.params, o, mass, load)
        self.model = compiled_model(self.xml)  # compiled once per process and plant
        self.data = mujoco.MjData(self.model)
        self.check_every_step = check_every_step
        self._rk4 = self.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
        self._index()
        self.report_applied = AppliedForces.wanted(self.model, o.drive)  # see advance
        self._bind_views()
        self._warn_base: list[int] = []
        self._mid_step = False  # read() ran mj_step1 on the current state
        self.reset(reference_q(self.params))

    # --- set-up -----------------------------------------------------------------------
    def _index(self) -> None:
        """``ids`` and the flat indices of the per-tick reading and branch check, once."""
        self.ids = ids = PlantIds.of(self.model)
        (b1, b2), (c1, c2), om, oc = ids.bar_qpos, ids.cable_tendon, 3 * ids.om, 3 * ids.oc
        plat, mid = 9 * ids.platform, ids.mid
        # flat indices: qpos b1, b2; ten c1, c2; O_m x, z; platform xmat [6], [0]
        self._i_reading = (b1, b2, c1, c2, om, om + 2, plat + 6, plat)
        # intermediate xmat [2], [8]; O_m x, O_c x, O_m z, O_c z; intermediate z
        self._i_branch = (9 * mid + 2, 9 * mid + 8, om, oc, om + 2, oc + 2, 3 * mid + 2)

    def reset(self, q: np.ndarray | None = None, loaded: bool = True) -> None:
        """Assemble the mechanism at rest in the analytic equilibrium of q.

        The commands are preloaded (``preloaded_command``) so that the servos already carry
        the static loads: the state is an equilibrium of the simulation up to the closures'
        micrometre compliance. With a load or a payload the equilibrium is the loaded one
        (``controllers.model.equilibrium``) unless ``loaded`` is False.

        Args:
            q: Actuator lengths [m], shape (4,); the model's assembly configuration if None.
            loaded: Start in the loaded equilibrium (when there is a load); False: in the
                gravity-free one (e.g. to fade the load in and let the plant find its own).

        Raises:
            InadmissibleError: if q violates a joint limit, spring range or taut-cable condition.
        """
        if q is None:  # read before mj_resetData, which zeroes the tendon lengths
            mujoco.mj_forward(self.model, self.data)
            q = self.measured_q()
        mujoco.mj_resetData(self.model, self.data)
        q = np.asarray(q, dtype=float)
        joints, ctrl = self._rest(q, loaded)
        for name, value in joints.items():
            self.data.qpos[self.ids.qpos[name]] = value
        self.command(ctrl.tolist())
        self._apply_load()
        mujoco.mj_forward(self.model, self.data)
        self._mid_step = False
        self._warn_base = self._warnings.tolist()

    def _rest(self, q: np.ndarray, loaded: bool) -> tuple[dict[str, float], np.ndarray]:
        """The joint values and preloaded commands of the plant at rest at q (``reset``)."""
        problems = kinematics.admissibility(q, self.params)
        if problems:
            raise InadmissibleError("reset(q): " + "; ".join(problems))
        if loaded and self._is_loaded():
            eq = equilibrium_loaded(q, self.params, self.load or Load(), self.mass)
            kp = self.model.actuator_gainprm[self.ids.actuator, 0]
            # the servos carry the loaded forces
            return joints_at_z(eq.z, self.params), q - eq.actuator_tensions / kp
        return joints_at(q, self.params), self.preloaded_command(q)

    def _bind_views(self) -> None:
        """Views into the data's fixed buffers, bound once (and again after a copy): the tick
        reads ~15 scalars per step from flat memoryviews (indexing one costs a third of
        ndarray.item(); building a view, e.g. warning.number, more than the reading)."""
        d = self.data
        self._m_qpos, self._m_ten = _flat(d.qpos), _flat(d.ten_length)
        self._m_sx, self._m_xmat, self._m_xpos = _flat(d.site_xpos), _flat(d.xmat), _flat(d.xpos)
        self._m_force, self._m_ctrl = _flat(d.actuator_force), _flat(d.ctrl)
        ramp = self.options.drive == "ramp"  # the set-points: ctrl (hold) or act (ramp)
        self._m_set = _flat(d.act) if ramp else self._m_ctrl
        self._b_qpos, self._b_ten = memoryview(d.qpos).cast("B"), memoryview(d.ten_length).cast("B")
        self._rec_split = len(self._b_qpos)  # record()'s row in bytes: qpos, then ten_length
        self._rec_end = self._rec_split + len(self._b_ten)
        self._warnings = d.warning.number  # a strided view: read with tolist()
        self._applied = AppliedForces(self.model, d)

    def __getstate__(self) -> dict[str, object]:
        """For copy and pickle: all but the memoryviews (MjModel and MjData copy themselves)."""
        return {k: v for k, v in self.__dict__.items() if not isinstance(v, memoryview)}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        # a pickled MjData comes back with a model of its own: copy it into data of ours
        data = mujoco.MjData(self.model)
        mujoco.mj_copyData(data, self.model, self.data)
        self.data = data
        self._bind_views()
        if self._mid_step:  # pickling drops the discrete integrator's efm_* of mj_step1: redo it
            mujoco.mj_step1(self.model, self.data)

    def _is_loaded(self) -> bool:
        ld, m = self.load, self.mass
        return (ld is not None and not ld.is_none()) or (m is not None and m.payload > 0)

    def _apply_load(self) -> None:
        """The load's constant force and torque on the payload body (at O_m), world axes, and
        the tissue slider at the tool-axis point nearest the anchor (mj_resetData zeroed both).
        """
        ld = self.load
        if ld is None:
            return
        if ld.has_tool_load:
            # MuJoCo's x-z plane is the paper's; counter-clockwise is about -y
            f = [ld.force[0], 0.0, ld.force[1], 0.0, -ld.torque, 0.0]
            self.data.xfrc_applied[self.model.body("payload").id] = f
        if ld.has_tissue:
            mujoco.mj_kinematics(self.model, self.data)
            p = self.data.site_xpos[self.ids.om]
            t = self.data.xmat[self.ids.platform].reshape(3, 3)[:, 2]  # the platform normal
            a = np.array([ld.anchor[0], 0.0, ld.anchor[1]])
            self.data.qpos[self.ids.qpos["tissue_slide"]] = float((a - p) @ t)

    def preloaded_command(self, q: np.ndarray) -> np.ndarray:
        """Set-points whose servo forces carry the static loads at q [m], shape (4,).

        A position servo exerts kp (ctrl - length): to hold the analytic equilibrium of q at
        rest, the bar servos are commanded C_i / kp beyond q (they push with the compression
        C_i) and the cables T_i / kp short of it (they pull with T_i). Without the preload
        the servos would first have to deflect, a start-up transient of ~1 mm.
        """
        t = statics.tensions(np.asarray(q, dtype=float), self.params)
        kp = self.model.actuator_gainprm[self.ids.actuator, 0]
        loads = np.array([-t.bars[0], -t.bars[1], -t.cables[0], -t.cables[1]])
        return np.asarray(q, dtype=float) + loads / kp

    # --- driving ------------------------------------------------------------------------
    # A control tick is read() -> command() -> advance(n): the readings belong to the state
    # at t, the command acts from t on (tick.ClosedLoop). step(n) is the same integration
    # for scripts that only command and wait, with every reading recomputed afterwards.
    def read(self) -> Reading:
        """Measure the current state at time t: the first half of a physics step.

        mj_step1 computes positions and velocities of the current state without advancing
        it, so every reading belongs to time t (after mj_step they lag qpos by one step).
        ``advance`` finishes the step under the command given in between.

        Returns:
            The reading at t; ``measured_q``, ``pose``, ``spring_lengths`` and ``record``
            read the same state until ``advance``.
        """
        mujoco.mj_step1(self.model, self.data)
        self._mid_step = True
        return self._reading()

    def record(self, out: memoryview, offset: int) -> None:
        """Copy the current state's joint positions and tendon lengths into a log.

        Args:
            out: A writable byte view of a float64 buffer (``TickBuffer``).
            offset: Byte offset there of [qpos..., ten_length...] ([m, rad], [m]),
                nq + ntendon doubles.
        """
        mid, end = offset + self._rec_split, offset + self._rec_end
        out[offset:mid] = self._b_qpos
        out[mid:end] = self._b_ten

    def command(self, q: Sequence[float], rate: Sequence[float] | None = None) -> None:
        """Set the four actuator set-points ``[rho_b1, rho_b2, rho_c1, rho_c2]`` [m] and, with
        ``ramp`` drives, the rate [m/s] they move at from now on (None: held)."""
        c = self._m_set
        c[0], c[1], c[2], c[3] = q
        if self._m_set is not self._m_ctrl:  # ramp: ctrl is the rate
            c = self._m_ctrl
            c[0], c[1], c[2], c[3] = rate or (0.0, 0.0, 0.0, 0.0)

    def commanded(self) -> list[float]:
        """The set-points in force ``[rho_b1, rho_b2, rho_c1, rho_c2]`` [m], 4 floats."""
        return self._m_set.tolist()

    def advance(self, n: int = 1, *, check: bool | None = None) -> list[float]:
        """Finish the current step under the current command, n physics steps in all.

        The step begun by ``read`` is finished with mj_step2 (mj_step1 runs first when
        ``read`` was not the last call), then n - 1 more with mj_step: the same integration
        as ``mj_step`` n times (under RK4, which mj_step2 does not integrate, n mj_step). Then
        positions and forces lag the state (``read`` or ``forward`` recompute them).

        Args:
            n: Physics steps, >= 1.
            check: Check afterwards (``check``); None: when ``check_every_step``.

        Returns:
            The actuator forces [N] of the state at t under the command (ramp drives under
            ``discrete``: what the first step applied, ``readings.AppliedForces``), nu floats.

        Raises:
            ConfigError: if n < 1.
            SimulationError: (when checked) on a MuJoCo warning, a non-finite state or a
                branch flip.
        """
        if n < 1:
            raise ConfigError(f"Plant.advance/step(n): n = {n} physics steps, must be >= 1")
        m, d = self.model, self.data
        if not self._mid_step:
            mujoco.mj_step1(m, d)
        self._mid_step = False
        # mj_step2 integrates with Euler under RK4 (MuJoCo's docs): n mj_step there
        (mujoco.mj_fwdActuation if self._rk4 else mujoco.mj_step2)(m, d)
        force = self._applied() if self.report_applied else self._m_force.tolist()
        if n > 1 or self._rk4:
            mujoco.mj_step(m, d, n if self._rk4 else n - 1)
        if self.check_every_step if check is None else check:
            self.check()
        return force

    def step(self, n: int = 1) -> None:
        """Advance the physics by n time steps (checked, unless check_every_step is False).

        ``advance(n)``, then ``forward()``: afterwards every reading (pose, lengths, forces)
        belongs to the new state.

        Raises:
            ConfigError: if n < 1.
            SimulationError: on a MuJoCo warning, a non-finite state or a branch flip.
        """
        self.advance(n, check=False)
        self.forward()
        if self.check_every_step:
            self.check()

    def forward(self) -> None:
        """Recompute every reading (positions, lengths, forces) of the current state under
        the current command, without advancing it (mj_forward)."""
        mujoco.mj_forward(self.model, self.data)
        self._mid_step = False

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Physics time step [s]."""
        return float(self.model.opt.timestep)

    # --- measuring ----------------------------------------------------------------------
    # Readings of the current data: valid after reset, read, step and set_state.
    def measured_q(self) -> np.ndarray:
        """Actual actuator lengths ``[rho_b1, rho_b2, rho_c1, rho_c2]`` [m], shape (4,)."""
        return np.array(self._reading().q)

    def pose(self) -> np.ndarray:
        """True end-effector pose [x, y, phi] ([m], [m], [rad]) in the frame of ``forward``."""
        return np.array(self._reading().pose)

    def _reading(self) -> Reading:
        b1, b2, c1, c2, ox, oz, r6, r0 = self._i_reading
        qpos, ten, sx, R = self._m_qpos, self._m_ten, self._m_sx, self._m_xmat
        return _new(Reading, (
            self.data.time,
            (qpos[b1], qpos[b2], ten[c1], ten[c2]),
            # O_m's x and z; xmat is row-major 3x3, its column 0 is the platform's x axis
            (sx[ox], sx[oz], math.atan2(R[r6], R[r0])),
        ))  # fmt: skip

    def spring_lengths(self) -> np.ndarray:
        """Lengths of the six equivalent springs [m], order of ``kinematics.spring_lengths``."""
        return self.ids.spring_lengths(self.data.ten_length)

    def tensions(self) -> PlantTensions:
        """Elastic spring forces, cable pulls and bar servo forces [N]."""
        p = self.params
        ell = self.spring_lengths()
        l0 = np.array([p.l0b] * 4 + [p.l0c] * 2)
        axial = self.ids.axial_forces(self.data.actuator_force)
        return PlantTensions(springs=p.K * (ell - l0), cables=axial[:2], bars=axial[2:])

    def kinetic_energy(self) -> float:
        """Kinetic energy [J]."""
        mujoco.mj_energyVel(self.model, self.data)
        return float(self.data.energy[1])

    def spring_energy(self) -> float:
        """Elastic energy stored in the spring tendons [J]."""
        m, d = self.model, self.data
        dl = d.ten_length - m.tendon_lengthspring[:, 0]
        return float(0.5 * np.sum(m.tendon_stiffness * dl * dl))

    # --- state --------------------------------------------------------------------------
    def get_state(self) -> np.ndarray:
        """Full integration state (time, qpos, qvel, act, ctrl, warm start...) for replay."""
        out = np.empty(mujoco.mj_stateSize(self.model, STATE_SPEC))
        mujoco.mj_getState(self.model, self.data, out, STATE_SPEC)
        return out

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from ``get_state`` and recompute derived quantities."""
        mujoco.mj_setState(self.model, self.data, np.asarray(state, dtype=float), STATE_SPEC)
        mujoco.mj_forward(self.model, self.data)
        self._mid_step = False

    # --- checks -------------------------------------------------------------------------
    def branch_ok(self) -> bool:
        """True while both crosses are on the analytic branch (tops above bottoms).

        The intermediate's frame must be above the base and upright, and O_m must lie above
        O_c along the intermediate's up axis (the cable cross's mirror branch has it below).
        """
        ux, uz, omx, ocx, omz, ocz, zmid = self._i_branch
        R, sx = self._m_xmat, self._m_sx
        ux, uz = R[ux], R[uz]  # intermediate's local z axis in world x, z
        h = (sx[omx] - sx[ocx]) * ux + (sx[omz] - sx[ocz]) * uz
        return self._m_xpos[zmid] > 0.0 and uz > 0.0 and h > 0.0

    def failure(self) -> str | None:
        """What went wrong since the last check: a new MuJoCo warning, a non-finite state or
        a branch flip (the message ``check`` raises), or None. A reported warning is not
        reported again."""
        counts = self._warnings.tolist()
        if counts != self._warn_base:  # cheap test first: it runs every control tick
            new = [w for w, c, b in zip(_WARNINGS, counts, self._warn_base, strict=True) if c > b]
            if new:
                self._warn_base = counts
                return f"MuJoCo warning at t = {self.time:.4f} s: {', '.join(new)}"
        if not math.isfinite(sum(self._m_qpos.tolist())):  # NaN or inf anywhere
            return f"non-finite state at t = {self.time:.4f} s"
        if not self.branch_ok():
            return (
                f"branch flip at t = {self.time:.4f} s: a cross left the analytic equilibrium "
                "branch (mirror configuration); ramp commands more slowly"
            )
        return None

    def check(self) -> None:
        """Raise SimulationError on a new MuJoCo warning, a non-finite state or a flip."""
        message = self.failure()
        if message is not None:
            raise SimulationError(message)

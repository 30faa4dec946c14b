"""The MuJoCo plant: the generated model with a small interface that scripts drive.

The plant uses the analytic geometry only to assemble the mechanism at rest in ``reset``; its
equilibria and dynamics come from MuJoCo alone.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import mujoco
import numpy as np

from controllers import dynamics, kinematics, statics
from controllers.equilibrium import equilibrium_loaded
from controllers.errors import InadmissibleError, SimulationError
from controllers.inertia import MassModel
from controllers.loads import Load
from controllers.params import Params
from tensegrity_sim.mjcf import ModelOptions, reference_q, robot_xml

__all__ = ["Plant", "PlantIds", "PlantTensions"]

_ACTUATORS = ("act_b1", "act_b2", "act_c1", "act_c2")
_HALF_SPRINGS = ("b_bottom", "b_top", "c_bottom", "c_top")
_WARNINGS = [w for w in mujoco.mjtWarning.__members__ if w != "mjNWARNING"]
# State saved for replay and restarts: time, positions, velocities, controls, warm start.
STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


class PlantTensions(NamedTuple):
    """Axial forces read from the simulation [N], tension positive.

    Attributes:
        springs: Elastic force of the six equivalent springs, order of
            ``kinematics.spring_lengths`` (b_bottom, b_top, b_left, b_right, c_bottom, c_top).
        cables: Pulling force of cables c1, c2 (0 when slack).
        bars: Force of the bar servos b1, b2 (negative: the bars are in compression).
    """

    springs: np.ndarray
    cables: np.ndarray
    bars: np.ndarray


class PlantIds(NamedTuple):
    """Indices into the model's arrays, for code that reads MuJoCo data directly (the loop).

    Attributes:
        qpos: qpos address of every joint, by name.
        bar_qpos: qpos addresses of the bar slides b1, b2 (qpos = bar length [m]).
        cable_tendon: Tendon ids of cables c1, c2 (ten_length = cable length [m]).
        actuator: Actuator ids b1, b2, c1, c2.
        om: Site id of O_m; oc: site id of O_c.
        platform: Body id of the platform; mid: body id of the intermediate component.
        half_springs: Tendon id pairs (left, right) of the split springs b_bottom, b_top,
            c_bottom, c_top.
        side_springs: Tendon ids of spring_b_left, spring_b_right.
    """

    qpos: dict[str, int]
    bar_qpos: tuple[int, int]
    cable_tendon: tuple[int, int]
    actuator: tuple[int, int, int, int]
    om: int
    oc: int
    platform: int
    mid: int
    half_springs: tuple[tuple[int, int], ...]
    side_springs: tuple[int, int]

    @classmethod
    def of(cls, m: mujoco.MjModel) -> PlantIds:
        """Look the indices up by name."""
        qpos = {m.joint(j).name: int(m.jnt_qposadr[j]) for j in range(m.njnt)}
        t = {m.tendon(i).name: i for i in range(m.ntendon)}
        return cls(
            qpos=qpos,
            bar_qpos=(qpos["bar_b1"], qpos["bar_b2"]),
            cable_tendon=(t["cable_c1"], t["cable_c2"]),
            actuator=tuple(m.actuator(a).id for a in _ACTUATORS),
            om=m.site("om").id,
            oc=m.site("oc").id,
            platform=m.body("platform").id,
            mid=m.body("intermediate").id,
            half_springs=tuple(
                (t[f"spring_{n}_left"], t[f"spring_{n}_right"]) for n in _HALF_SPRINGS
            ),
            side_springs=(t["spring_b_left"], t["spring_b_right"]),
        )

    def spring_lengths(self, ten_length: np.ndarray) -> np.ndarray:
        """Equivalent spring lengths [m] from tendon lengths, shape (..., 6).

        Args:
            ten_length: ``data.ten_length`` [m], shape (ntendon,) or (n, ntendon).
        """
        L = np.asarray(ten_length)
        h, s = self.half_springs, self.side_springs
        return np.stack(
            [L[..., h[0][0]] + L[..., h[0][1]], L[..., h[1][0]] + L[..., h[1][1]],
             L[..., s[0]], L[..., s[1]],
             L[..., h[2][0]] + L[..., h[2][1]], L[..., h[3][0]] + L[..., h[3][1]]],
            axis=-1,
        )  # fmt: skip

    def axial_forces(self, actuator_force: np.ndarray) -> np.ndarray:
        """[cable c1, cable c2, bar b1, bar b2] tensions [N] from actuator forces, shape (..., 4).

        A cable servo pulls with a negative force; a bar servo pushes (compression) with a
        positive one; both become tension-positive.
        """
        f = np.asarray(actuator_force)
        a = self.actuator
        return -np.stack([f[..., a[2]], f[..., a[3]], f[..., a[0]], f[..., a[1]]], axis=-1)


class Plant:
    """The simulated manipulator.

    Args:
        params: Robot parameters (Table 1 by default).
        options: Numerical settings of the model (time step, servo gains, gravity).
        gravity: Shortcut for ``options.gravity`` (off by default, as in the paper).
        check_every_step: Check warnings and the equilibrium branch after every ``step`` call
            (cheap); when False, call ``check()`` yourself.
        mass: Mass table figures (``controllers.inertia.MassModel``; the payload at O_m).
        load: Gravity and tool loads (``controllers.loads.Load``); None: none (gravity as
            ``options.gravity``). The constant force and torque are set in ``reset``.
    """

    def __init__(
        self,
        params: Params | None = None,
        options: ModelOptions | None = None,
        *,
        gravity: bool | None = None,
        check_every_step: bool = True,
        mass: MassModel | None = None,
        load: Load | None = None,
    ) -> None:
        self.params = params or Params()
        o = options or ModelOptions()
        if gravity is not None and gravity != o.gravity:
            o = dataclasses.replace(o, gravity=gravity)
        self.options = o
        self.mass = mass
        self.load = load
        self.xml = robot_xml(self.params, o, mass, load)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.check_every_step = check_every_step
        self.ids = PlantIds.of(self.model)
        self._warn_base = np.zeros(len(_WARNINGS), dtype=int)
        self.reset(reference_q(self.params))

    # --- set-up -----------------------------------------------------------------------
    def reset(self, q: np.ndarray | None = None, loaded: bool = True) -> None:
        """Assemble the mechanism at rest in the analytic equilibrium of q.

        The commands are preloaded (``preloaded_command``) so that the servos already carry
        the static loads: the state is an equilibrium of the simulation up to the closures'
        micrometre compliance. With a load or a payload the equilibrium is the loaded one
        (``controllers.equilibrium``) unless ``loaded`` is False.

        Args:
            q: Actuator lengths [m], shape (4,); the model's assembly configuration if None.
            loaded: Start in the loaded equilibrium (when there is a load); False: in the
                gravity-free one (e.g. to fade the load in and let the plant find its own).

        Raises:
            InadmissibleError: if q violates a joint limit, spring range or taut-cable condition.
        """
        mujoco.mj_resetData(self.model, self.data)
        if q is None:
            q = self.measured_q()
        q = np.asarray(q, dtype=float)
        problems = kinematics.admissibility(q, self.params)
        if problems:
            raise InadmissibleError("reset(q): " + "; ".join(problems))
        if loaded and self._is_loaded():
            eq = equilibrium_loaded(q, self.params, self.load or Load(), self.mass)
            joints = self._assembly_from_z(eq.z)
            kp = self.model.actuator_gainprm[self.ids.actuator, 0]
            ctrl = q - eq.actuator_tensions / kp  # the servos carry the loaded forces
        else:
            joints = self._assembly(q)
            ctrl = self.preloaded_command(q)
        for name, value in joints.items():
            self.data.qpos[self.ids.qpos[name]] = value
        self.data.ctrl[:] = ctrl
        self._apply_load()
        mujoco.mj_forward(self.model, self.data)
        self._warn_base = self._warning_counts()

    def _is_loaded(self) -> bool:
        ld, m = self.load, self.mass
        return (ld is not None and not ld.is_none()) or (m is not None and m.payload > 0)

    def _assembly_from_z(self, z: np.ndarray) -> dict[str, float]:
        """Joint values placing every body as the coordinates z (``controllers.dynamics``)."""
        fr = dynamics.body_frames(z, self.params)
        pts = {k: fr[b][0] for k, b in (("A1", "node_a1"), ("B1", "node_b1"),
               ("A2", "node_a2"), ("B2", "bar_b1_rod"), ("A3", "node_a3"), ("B3", "node_b3"),
               ("A4", "node_a4"), ("B4", "platform"), ("Ob", "intermediate"),
               ("Om", "platform"))}  # fmt: skip
        um, up = fr["intermediate"][1], fr["platform"][1]
        B4 = fr["bar_c1"][0] + self.params.L * fr["bar_c1"][1]
        Oc = fr["intermediate"][0] + 2 * self.params.lp * np.array([-um[1], um[0]])

        def ang(v):
            return math.atan2(float(v[1]), float(v[0]))

        th1, th2 = ang(pts["B2"] - pts["A1"]), ang(pts["A2"] - pts["B1"])
        mid = ang(um)
        g1, g2 = ang(B4 - pts["A3"]), ang(pts["A4"] - pts["B3"])
        return {
            "rail_a1": float(pts["A1"][0]), "rail_b1": float(pts["B1"][0]),
            "hinge_b1": th1, "hinge_b2": th2, "bar_b1": float(z[0]), "bar_b2": float(z[1]),
            "hinge_mid": mid - th1, "rail_b2": float((pts["B2"] - pts["Ob"]) @ um),
            "rail_a2": float((pts["A2"] - pts["Ob"]) @ um),
            "rail_a3": float((pts["A3"] - Oc) @ um), "rail_b3": float((pts["B3"] - Oc) @ um),
            "hinge_bar_c1": g1 - mid, "hinge_bar_c2": g2 - mid,
            "hinge_platform": ang(up) - g1, "rail_b4": float((B4 - pts["Om"]) @ up),
            "rail_a4": float((pts["A4"] - pts["Om"]) @ up),
        }  # fmt: skip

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

    def _assembly(self, q: np.ndarray) -> dict[str, float]:
        """Joint values that place every body at the analytic equilibrium of q."""
        n = kinematics.nodes(q, self.params)
        s = 0.5 * math.hypot(q[0], q[1])
        a = math.sqrt(self.params.L**2 - q[2] * q[3])

        def ang(v):
            return math.atan2(float(v[1]), float(v[0]))

        th1, th2 = ang(n.B2 - n.A1), ang(n.A2 - n.B1)
        g1, g2 = ang(n.B4 - n.A3), ang(n.A4 - n.B3)
        phi = ang(n.B4 - n.A4)
        return {
            "rail_a1": -s / 2, "rail_b1": s / 2,
            "hinge_b1": th1, "hinge_b2": th2, "bar_b1": q[0], "bar_b2": q[1],
            "hinge_mid": -th1, "rail_b2": s / 2, "rail_a2": -s / 2,
            "rail_a3": -a / 2, "rail_b3": a / 2,
            "hinge_bar_c1": g1, "hinge_bar_c2": g2,
            "hinge_platform": phi - g1, "rail_b4": a / 2, "rail_a4": -a / 2,
        }  # fmt: skip

    # --- driving ------------------------------------------------------------------------
    def command(self, q: np.ndarray) -> None:
        """Set the four actuator set-points [rho_b1, rho_b2, rho_c1, rho_c2] [m]."""
        self.data.ctrl[:] = q

    def step(self, n: int = 1) -> None:
        """Advance the physics by n time steps (checked, unless check_every_step is False).

        Afterwards every reading (pose, lengths, forces) belongs to the new state: mj_step
        leaves positions and forces of the state before its last integration, so they are
        recomputed (mj_forward, which does not change the state).

        Raises:
            SimulationError: on a MuJoCo warning, a non-finite state or a branch flip.
        """
        mujoco.mj_step(self.model, self.data, n)
        mujoco.mj_forward(self.model, self.data)
        if self.check_every_step:
            self.check()

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Physics time step [s]."""
        return float(self.model.opt.timestep)

    # --- measuring ----------------------------------------------------------------------
    def measured_q(self) -> np.ndarray:
        """Actual actuator lengths [rho_b1, rho_b2, rho_c1, rho_c2] [m], shape (4,)."""
        d = self.data
        return np.array(
            [
                d.qpos[self.ids.bar_qpos[0]],
                d.qpos[self.ids.bar_qpos[1]],
                d.ten_length[self.ids.cable_tendon[0]],
                d.ten_length[self.ids.cable_tendon[1]],
            ]
        )

    def pose(self) -> np.ndarray:
        """True end-effector pose [x, y, phi] ([m], [m], [rad]) in the frame of ``forward``."""
        d = self.data
        p = d.site_xpos[self.ids.om]
        R = d.xmat[self.ids.platform]  # row-major 3x3: column 0 is the platform's x axis
        return np.array([p[0], p[2], math.atan2(R[6], R[0])])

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

    # --- checks -------------------------------------------------------------------------
    def _warning_counts(self) -> np.ndarray:
        return self.data.warning.number.copy()

    def branch_ok(self) -> bool:
        """True while both crosses are on the analytic branch (tops above bottoms).

        The intermediate's frame must be above the base and upright, and O_m must lie above
        O_c along the intermediate's up axis (the cable cross's mirror branch has it below).
        """
        d = self.data
        R, mid = d.xmat, self.ids.mid
        ux, uz = R.item(mid, 2), R.item(mid, 8)  # intermediate's local z axis in world x, z
        sx, om, oc = d.site_xpos, self.ids.om, self.ids.oc
        h = (sx.item(om, 0) - sx.item(oc, 0)) * ux + (sx.item(om, 2) - sx.item(oc, 2)) * uz
        return d.xpos.item(mid, 2) > 0.0 and uz > 0.0 and h > 0.0

    def check(self) -> None:
        """Raise SimulationError on a new MuJoCo warning, a non-finite state or a flip."""
        counts = self.data.warning.number
        if (counts > self._warn_base).any():
            new = [w for w, c, b in zip(_WARNINGS, counts, self._warn_base, strict=True) if c > b]
            self._warn_base = counts.copy()
            raise SimulationError(f"MuJoCo warning at t = {self.time:.4f} s: {', '.join(new)}")
        if not math.isfinite(self.data.qpos.sum()):
            raise SimulationError(f"non-finite state at t = {self.time:.4f} s")
        if not self.branch_ok():
            raise SimulationError(
                f"branch flip at t = {self.time:.4f} s: a cross left the analytic equilibrium "
                "branch (mirror configuration); ramp commands more slowly"
            )

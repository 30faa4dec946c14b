"""The plant of any stack of crosses: ``StackPlant``, its indices ``StackIds``, and
``make_plant`` (the one way to build a plant for a robot).

A ``StackPlant`` is a ``tensegrity_sim.plant.plant.Plant`` whose model is generated from a
``Stack`` (``tensegrity_sim.plant.mjcf``, indexed names of ``controllers.model.stack_names``)
and whose readings have 2N actuators: the control tick (``read``, ``command``, ``advance``),
the state, the warnings, the checks and the loads (gravity, a payload at O_m, a tool force
and torque, the tissue) are the paper plant's. It is assembled at rest in the gravity-free
equilibrium of q (``controllers.model.stack_kinematics.nodes``, servos preloaded with
``stack_statics.tensions``) or, with a load, in the loaded one
(``controllers.model.equilibrium``, servos preloaded with its pulls).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from controllers.errors import InadmissibleError
from controllers.model import stack_statics
from controllers.model.equilibrium import equilibrium_loaded
from controllers.model.inertia import MassModel
from controllers.model.loads import Load
from controllers.model.stack import Robot, Stack
from controllers.model.stack_names import stage_names
from tensegrity_sim.plant.mjcf import ModelOptions
from tensegrity_sim.plant.placement import joints_at_stack, joints_at_stack_z
from tensegrity_sim.plant.plant import Plant, PlantTensions, Reading, _new

__all__ = ["StackIds", "StackPlant", "make_plant"]


class StackIds(NamedTuple):
    """Indices into a stack model's arrays, looked up by name once.

    Attributes:
        qpos: qpos address of every joint, by name.
        reads: Per actuator (bottom-up) where its length is: ``(0, qpos address)`` for a bar's
            slide, ``(1, tendon id)`` for a cable.
        actuator: Actuator ids, bottom-up.
        cables: Positions in q of the cable actuators; bars: of the bar actuators.
        om: Site id of O_m; platform: body id of the platform.
        springs: Per equivalent spring (``Stack.spring_names``) its tendon ids (two halves,
            or one side spring).
        branch: Per stage (site id of O_bot, site id of O_top, body id holding the rail below,
            body id of the component above; -1 for the world's base).
    """

    qpos: dict[str, int]
    reads: tuple[tuple[int, int], ...]
    actuator: tuple[int, ...]
    cables: tuple[int, ...]
    bars: tuple[int, ...]
    om: int
    platform: int
    springs: tuple[tuple[int, ...], ...]
    branch: tuple[tuple[int, int, int, int], ...]

    @classmethod
    def of(cls, m: mujoco.MjModel, stack: Stack) -> StackIds:
        """Look the indices up by name (``stage_names(stack)``)."""
        qpos = {m.joint(j).name: int(m.jnt_qposadr[j]) for j in range(m.njnt)}
        names = stage_names(stack)
        reads, acts, springs, branch = [], [], [], []
        for k, (st, nm) in enumerate(zip(stack.stages, names, strict=True)):
            for a, drive in zip(nm.actuators, nm.drives, strict=True):
                acts.append(m.actuator(f"act_{a}").id)
                reads.append((1, m.tendon(drive).id) if st.is_cables else (0, qpos[drive]))
            t = m.tendon
            springs += [(t(f"{nm.springs}_{side}_left").id, t(f"{nm.springs}_{side}_right").id)
                        for side in ("bottom", "top")]  # fmt: skip
            if not st.is_cables:
                springs += [(t(f"{nm.springs}_left").id,), (t(f"{nm.springs}_right").id,)]
            below = -1 if k == 0 else m.body(names[k - 1].component).id
            branch.append((m.site(nm.o_bot).id, m.site(nm.o_top).id, below,
                           m.body(nm.component).id))  # fmt: skip
        return cls(qpos, tuple(reads), tuple(acts), stack.cable_actuators,
                   stack.bar_actuators, m.site("om").id, m.body("platform").id,
                   tuple(springs), tuple(branch))  # fmt: skip

    def spring_lengths(self, ten_length: np.ndarray) -> np.ndarray:
        """Equivalent spring lengths [m] from tendon lengths, shape (..., S)."""
        L = np.asarray(ten_length)
        return np.stack([sum(L[..., i] for i in ids) for ids in self.springs], axis=-1)

    def axial_forces(self, actuator_force: np.ndarray) -> np.ndarray:
        """[cable pulls..., bar forces...] [N], tension positive, from actuator forces (the
        order of the paper's ``PlantIds.axial_forces``: cables first), shape (..., 2N)."""
        f = -np.asarray(actuator_force)
        a = self.actuator
        return np.stack([f[..., a[i]] for i in (*self.cables, *self.bars)], axis=-1)


class StackPlant(Plant):
    """The simulated stack: ``Plant`` with 2N actuators (see the module docstring).

    Args:
        params: The stack.
        options, gravity, check_every_step, mass, load: As ``Plant``'s.
    """

    def __init__(self, params: Stack, options: ModelOptions | None = None, *,
                 gravity: bool | None = None, check_every_step: bool = True,
                 mass: MassModel | None = None, load: Load | None = None) -> None:  # fmt: skip
        super().__init__(params, options, gravity=gravity, check_every_step=check_every_step,
                         mass=mass, load=load)  # fmt: skip

    def _index(self) -> None:
        self.ids = ids = StackIds.of(self.model, self.params)
        self._n = len(ids.actuator)
        self._i_pose = (3 * ids.om, 3 * ids.om + 2, 9 * ids.platform + 6, 9 * ids.platform)
        # per stage: cable cross?, flat site_xpos of O_bot and O_top, flat xmat of the body
        # below (-1: the world) and above (column 2 of xmat, the body's z axis: [2], [8])
        self._i_stages = tuple(
            (st.is_cables, 3 * ob, 3 * ot, -1 if below < 0 else 9 * below, 9 * above)
            for st, (ob, ot, below, above) in zip(self.params.stages, ids.branch, strict=True)
        )

    def _rest(self, q: np.ndarray, loaded: bool) -> tuple[dict[str, float], np.ndarray]:
        problems = stack_statics.admissibility(q, self.params)
        if problems:
            raise InadmissibleError("reset(q): " + "; ".join(problems))
        if loaded and self._is_loaded():  # the servos carry the loaded pulls
            eq = equilibrium_loaded(q, self.params, self.load or Load(), self.mass)
            kp = self.model.actuator_gainprm[list(self.ids.actuator), 0]
            return joints_at_stack_z(eq.z, self.params), q - eq.actuator_tensions / kp
        return joints_at_stack(q, self.params), self.preloaded_command(q)

    def preloaded_command(self, q: np.ndarray) -> np.ndarray:
        """Set-points whose servo forces carry the static loads at q [m], shape (2N,):
        ``q - axial / kp`` (bars pushed beyond q by their compression, cables pulled short)."""
        q = np.asarray(q, dtype=float)
        axial = stack_statics.tensions(q, self.params).actuators
        return q - axial / self.model.actuator_gainprm[list(self.ids.actuator), 0]

    def command(self, q: Sequence[float], rate: Sequence[float] | None = None) -> None:
        """Set the 2N actuator set-points [m], bottom-up, and, with ``ramp`` drives, the rate
        [m/s] they move at from now on (None: held); ``Plant.command`` for 2N actuators (the
        set-points in ctrl, or under ``ramp`` in act with the rate in ctrl)."""
        c = self._m_set
        for i, v in enumerate(q):
            c[i] = v
        if c is not self._m_ctrl:  # ramp: ctrl is the rate
            c = self._m_ctrl
            for i, v in enumerate(rate or (0.0,) * self._n):
                c[i] = v

    def _reading(self) -> Reading:
        qpos, ten, sx, R = self._m_qpos, self._m_ten, self._m_sx, self._m_xmat
        ox, oz, r6, r0 = self._i_pose
        q = tuple(ten[i] if kind else qpos[i] for kind, i in self.ids.reads)
        return _new(Reading, (self.data.time, q, (sx[ox], sx[oz], math.atan2(R[r6], R[r0]))))

    def tensions(self) -> PlantTensions:
        """Elastic spring forces, cable pulls and bar servo forces [N] (every stage's)."""
        st = self.params
        l0 = np.array([s.l0 for s in st.stages for _ in range(2 if s.is_cables else 4)])
        K = np.array([s.K for s in st.stages for _ in range(2 if s.is_cables else 4)])
        axial = self.ids.axial_forces(self.data.actuator_force)
        nc = len(self.ids.cables)
        return PlantTensions(springs=K * (self.spring_lengths() - l0), cables=axial[:nc],
                             bars=axial[nc:])  # fmt: skip

    def branch_ok(self) -> bool:
        """True while every cross is on the analytic branch: its top rail centre above its
        bottom one along the rail below's normal, and a bar cross's top rail upright."""
        sx, R = self._m_sx, self._m_xmat  # flat views (read every tick: no numpy)
        for cables, ob, ot, below, above in self._i_stages:
            ux, uz = (0.0, 1.0) if below < 0 else (R[below + 2], R[below + 8])
            if (sx[ot] - sx[ob]) * ux + (sx[ot + 2] - sx[ob + 2]) * uz <= 0.0:
                return False
            if not cables and R[above + 2] * ux + R[above + 8] * uz <= 0.0:
                return False
        return True


def make_plant(robot: Robot, options: ModelOptions | None = None, **kw) -> Plant:
    """The plant of a robot: the paper's ``Plant`` for ``Params``, a ``StackPlant`` for a
    ``Stack`` (keyword arguments as ``Plant``'s)."""
    if isinstance(robot, Stack):
        return StackPlant(robot, options, **kw)
    return Plant(robot, options, **kw)

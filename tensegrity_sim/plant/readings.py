"""What the plant reads, and where in MuJoCo's arrays: ``Reading``, ``PlantTensions``,
``PlantIds``, and the servo forces a ``discrete`` step applied (``AppliedForces``).

``PlantIds`` looks the generated model's joints, tendons, sites, bodies and actuators up by
name once; the log columns (spring lengths, axial forces) are computed from the arrays it
indexes. ``tensegrity_sim.plant.plant.Plant`` returns the two readings.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

__all__ = ["AppliedForces", "PlantIds", "PlantTensions", "Reading"]

_ACTUATORS = ("act_b1", "act_b2", "act_c1", "act_c2")
_HALF_SPRINGS = ("b_bottom", "b_top", "c_bottom", "c_top")


class Reading(NamedTuple):
    """The plant's state at time t, as a control tick measures it (``Plant.read``).

    Attributes:
        t: Simulated time [s].
        q: Measured actuator lengths (rho_b1, rho_b2, rho_c1, rho_c2) [m], 4 floats.
        pose: True end-effector pose (x [m], y [m], phi [rad]) in the frame of ``forward``,
            3 floats.
    """

    t: float
    q: tuple[float, float, float, float]
    pose: tuple[float, float, float]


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
    """Indices into the model's arrays (the plant's readings; log columns computed from them).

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


class AppliedForces:
    """The actuator forces [N] the ``discrete`` integrator applied over the step just taken
    (call it right after ``mj_step2``), for the plant's fixed-gain affine-bias servos.

    MuJoCo's discrete step (MuJoCo 4.1.0, doc/computation/index.rst, eq. ``eq_discrete_update``
    and "Discrete-time"; the integrator came in 3.13.0, after the fetched source snapshot
    a7255075) solves (M + hD + h^2 K) a = f(q, v) - h K v + J^T f_c with K = -df/dq and
    D = -df/dv, the actuator gains among them, so the force that moved the bodies is the servo
    force at the end of the step, to first order:

        F_applied = F + b1 h Ldot+ + b2 (Ldot+ - Ldot),

    F = ``actuator_force``, computed by mj_step2's mj_fwdActuation from the state at the
    step's start (src/engine/engine_forward.c at a7255075, lines 800-855: gain times act, or
    the next act with actearly, plus b0 + b1 length + b2 velocity), b1 = -kp and b2 = -kv
    (``biasprm``), Ldot = ``actuator_velocity`` (the start's: the integration does not redo
    it), Ldot+ = moment qvel (the end's). A force clamped by its forcerange adds no
    derivative (``mjd_actuator_vel``, src/engine/engine_derivative.c lines 2374-2388: "skip
    if force is clamped by forcerange"): there F is applied. Measured with MuJoCo 4.1.0
    (tests/tensegrity_sim/plant/test_applied_forces.py): the step's m (v+ - v)/h on one
    body to 1e-12 N, with and without integrator activation dynamics and actearly, clamped
    or not; within the range the applied force may leave it (a pull-only cable may push).

    Args:
        m: The model.
        d: Its data, whose buffers the views are bound to (bind anew after a copy).
    """

    __slots__ = ("_prm", "_views")

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        h = m.opt.timestep
        lim, rng, prm = m.actuator_forcelimited, m.actuator_forcerange, m.actuator_biasprm
        # per actuator: b1 h, b2 and the open range where MuJoCo keeps the derivatives
        self._prm = [(float(prm[i, 1] * h), float(prm[i, 2]),
                      float(rng[i, 0]) if lim[i] else -math.inf,
                      float(rng[i, 1]) if lim[i] else math.inf) for i in range(m.nu)]  # fmt: skip
        # flat views bound once (a tick reads ~20 scalars; an MjData attribute costs ~1 us)
        self._views = tuple(memoryview(a).cast("B").cast(a.dtype.char) for a in (
            d.actuator_force, d.actuator_velocity, d.actuator_moment, d.moment_colind,
            d.moment_rowadr, d.moment_rownnz, d.qvel))  # fmt: skip

    @staticmethod
    def wanted(m: mujoco.MjModel, drive: str) -> bool:
        """True where ``actuator_force`` is not the force the step applies and the plant must
        report these instead: the ``discrete`` integrator with ``ramp`` drives.

        Under ``hold`` the start-of-step force is the pull at the tick's instant (the converged
        reference's, to 0.03 N); after the set-point's jump the step applies its backward-Euler
        end-of-step force, the pull of no instant (1.25 N off; docs/integration.md, "Pulls
        under ramp drives"). Other integrators apply the start-of-step position feedback.
        ``Plant.report_applied`` holds the answer (set it to study the other report).
        """
        discrete = getattr(mujoco.mjtIntegrator, "mjINT_DISCRETE", None)  # MuJoCo >= 3.13
        return drive == "ramp" and discrete is not None and m.opt.integrator == discrete

    def __getstate__(self) -> list[tuple[float, float, float, float]]:
        return self._prm  # the views are bound anew to the copy's data (Plant._bind_views)

    def __setstate__(self, prm: list[tuple[float, float, float, float]]) -> None:
        self._prm, self._views = prm, ()

    def __call__(self) -> list[float]:
        """The forces applied over the step just taken [N], nu floats."""
        f, vel, mom, col, adr, nnz, qvel = self._views
        out = f.tolist()
        for i, (b1h, b2, lo, hi) in enumerate(self._prm):
            if lo < out[i] < hi:
                a = adr[i]
                v_end = sum(mom[j] * qvel[col[j]] for j in range(a, a + nnz[i]))
                out[i] += b1h * v_end + b2 * (v_end - vel[i])
        return out

"""What the plant reads, and where in MuJoCo's arrays: ``Reading``, ``PlantTensions``,
``PlantIds``.

``PlantIds`` looks the generated model's joints, tendons, sites, bodies and actuators up by
name once; the log columns (spring lengths, axial forces) are computed from the arrays it
indexes. ``tensegrity_sim.plant.plant.Plant`` returns the two readings.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

__all__ = ["PlantIds", "PlantTensions", "Reading"]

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

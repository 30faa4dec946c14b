"""Mass distribution of the simulated manipulator: which body carries which mass and inertia.

Stated once, in SI, and read by both sides: the MJCF generator writes every body's
``<inertial>`` from ``mass_distribution`` (its geoms are massless visuals), and the independent
dynamics model (``controllers.model.dynamics``) builds its mass matrix from the same table, so the
two cannot drift. Table 1 gives the bar mass m_b and the mass m_p of the intermediate component and
of the platform; the rest is what the model adds, with its reason:

* six small node bodies (A1, B1, A2, A3, B3, A4) that slide on the rails: the paper's nodes are
  massless, but a massless body on a joint makes the mass matrix singular;
* each actuated bar is a telescope: a sleeve hinged at its node and a rod sliding in it, each
  carrying half of m_b as a uniform capsule;
* the cable cross's fixed bars are uniform capsules of mass m_b;
* the intermediate component and the platform are uniform boxes of mass m_p.

Body axes (those of the MJCF bodies): ``along`` the bar or rail, ``normal`` to it in the plane
(the MJCF body z), and ``out`` of the plane (MJCF y); in-plane rotation is about ``out``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from controllers.model import checks
from controllers.model.params import Params

__all__ = ["BODY_ANCHORS", "BodyMass", "MassModel", "mass_distribution"]

# The point each body's centre of mass is measured from (see BodyMass.com). With
# MassModel.payload > 0 a ``payload`` body joins them, fixed to the platform, anchored at O_m
# with the platform's axes (``controllers.model.dynamics.FIXED_TO``).
BODY_ANCHORS = {
    "node_a1": "A1",
    "node_b1": "B1",
    "node_a2": "A2",
    "node_a3": "A3",
    "node_b3": "B3",
    "node_a4": "A4",
    "bar_b1_sleeve": "A1 (hinge), axes along A1->B2",
    "bar_b1_rod": "B2 (tip), axes along A1->B2",
    "bar_b2_sleeve": "B1 (hinge), axes along B1->A2",
    "bar_b2_rod": "A2 (tip), axes along B1->A2",
    "intermediate": "O_b (lower rail centre), axes along A2->B2",
    "bar_c1": "A3 (hinge), axes along A3->B4",
    "bar_c2": "B3 (hinge), axes along B3->A4",
    "platform": "O_m (rail centre), axes along A4->B4",
}


@dataclass(frozen=True)
class BodyMass:
    """Mass properties of one rigid body.

    Attributes:
        name: Name of the MJCF body.
        mass: Mass [kg].
        com: Centre of mass from the body's anchor (``BODY_ANCHORS``), in the body's axes
            (along, normal) [m].
        inertia: Principal moments about the centre of mass in the body's axes (along, out of
            the plane, normal) [kg m^2]; ``inertia[1]`` is the one planar motion excites.
    """

    name: str
    mass: float
    com: tuple[float, float]
    inertia: tuple[float, float, float]


_RATIOS = ("sleeve_share", "telescope_ratio")  # dimensionless figures of MassModel


@dataclass(frozen=True)
class MassModel:
    """The figures of the mass distribution that Table 1 does not give (SI).

    Attributes:
        node_mass: Mass of each sliding node body [kg] (small, stated; nodes are massless in
            the paper).
        node_radius: Radius of a node sphere [m].
        sleeve_share: Share of m_b carried by an actuated bar's sleeve (the rod has the rest).
        telescope_ratio: Length of the sleeve and of the rod as a fraction of rho_b_min.
        sleeve_radius: Radius of an actuated bar's sleeve capsule [m].
        rod_radius: Radius of an actuated bar's rod capsule [m].
        fixed_bar_radius: Radius of a fixed bar of the cable cross [m].
        box_half_depth: Half depth (out of the plane) of the intermediate and platform boxes [m].
        rail_margin: Half width of the intermediate's box beyond half the largest bar-cross side
            [m] (the rails have the same half width).
        platform_margin: Half width of the platform box beyond L/2 [m].
        platform_half_thickness: Half thickness of the platform box above its rail [m].
        payload: Mass of a tool or payload carried at O_m [kg] (0: none; the paper has none),
            a small sphere of radius ``payload_radius`` centred on O_m.
        payload_radius: Radius of the payload's sphere [m].
    """

    node_mass: float = 0.01
    node_radius: float = 0.007
    sleeve_share: float = 0.5
    telescope_ratio: float = 0.8
    sleeve_radius: float = 0.008
    rod_radius: float = 0.005
    fixed_bar_radius: float = 0.007
    box_half_depth: float = 0.015
    rail_margin: float = 0.03
    platform_margin: float = 0.02
    platform_half_thickness: float = 0.006
    payload: float = 0.0
    payload_radius: float = 0.02

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            # margins and the payload may be 0, every other figure is > 0; a share is < 1
            none_allowed = f.name.endswith("_margin") or f.name == "payload"
            hi = 1.0 if f.name == "sleeve_share" else math.inf
            unit = "kg" if f.name.endswith("mass") or f.name == "payload" else "m"
            v = checks.real(
                getattr(self, f.name), f"MassModel.{f.name}", lo=0.0, lo_open=not none_allowed,
                hi=hi, hi_open=hi < math.inf, unit="" if f.name in _RATIOS else unit,
            )  # fmt: skip
            object.__setattr__(self, f.name, v)

    def telescope_length(self, params: Params) -> float:
        """Length of each sleeve and rod of the actuated bars [m]."""
        return self.telescope_ratio * params.rho_b_min

    def rail_half_width(self, params: Params) -> float:
        """Half width of the base rail and of the intermediate component [m]."""
        return 0.5 * params.rho_b_max / math.sqrt(2.0) + self.rail_margin

    def platform_half_width(self, params: Params) -> float:
        """Half width of the end-effector platform [m]."""
        return 0.5 * params.L + self.platform_margin


def _capsule(mass: float, radius: float, length: float) -> tuple[float, float, float]:
    """Principal moments (axial, transverse, transverse) of a uniform capsule [kg m^2].

    length is the cylinder's (the distance between the hemispheres' centres).
    """
    v_cyl = math.pi * radius**2 * length
    v_sph = 4.0 / 3.0 * math.pi * radius**3
    m_cyl = mass * v_cyl / (v_cyl + v_sph)
    m_sph = mass - m_cyl
    axial = m_cyl * radius**2 / 2 + m_sph * 2 * radius**2 / 5
    transverse = m_cyl * (3 * radius**2 + length**2) / 12 + m_sph * (
        2 * radius**2 / 5 + length**2 / 4 + 3 * length * radius / 8
    )
    return (axial, transverse, transverse)


def _box(mass: float, hx: float, hy: float, hz: float) -> tuple[float, float, float]:
    """Principal moments of a uniform box of half sizes (hx, hy, hz) [kg m^2]."""
    return (mass * (hy**2 + hz**2) / 3, mass * (hx**2 + hz**2) / 3, mass * (hx**2 + hy**2) / 3)


def mass_distribution(params: Params, model: MassModel | None = None) -> dict[str, BodyMass]:
    """Every body's mass, centre of mass and inertia, by MJCF body name.

    Args:
        params: Robot parameters (m_b, m_p, L, l_p, rho_b_min, rho_b_max).
        model: Figures beyond Table 1; ``MassModel()`` by default.

    Returns:
        Body name -> BodyMass; the total mass is 4 m_b + 2 m_p + 6 node_mass (+ payload: a
        ``payload`` body fixed to the platform, anchored at O_m, only when payload > 0).
    """
    m = model or MassModel()
    out: dict[str, BodyMass] = {}
    sphere = 0.4 * m.node_mass * m.node_radius**2
    for n in ("a1", "b1", "a2", "a3", "b3", "a4"):
        out[f"node_{n}"] = BodyMass(f"node_{n}", m.node_mass, (0.0, 0.0), (sphere,) * 3)
    ell = m.telescope_length(params)
    m_sleeve = m.sleeve_share * params.mb
    m_rod = params.mb - m_sleeve
    for i in (1, 2):
        out[f"bar_b{i}_sleeve"] = BodyMass(
            f"bar_b{i}_sleeve", m_sleeve, (ell / 2, 0.0), _capsule(m_sleeve, m.sleeve_radius, ell)
        )
        out[f"bar_b{i}_rod"] = BodyMass(
            f"bar_b{i}_rod", m_rod, (-ell / 2, 0.0), _capsule(m_rod, m.rod_radius, ell)
        )
    hx = m.rail_half_width(params)
    out["intermediate"] = BodyMass(
        "intermediate",
        params.mp,
        (0.0, params.lp),
        _box(params.mp, hx, m.box_half_depth, params.lp),
    )
    for i in (1, 2):
        out[f"bar_c{i}"] = BodyMass(
            f"bar_c{i}",
            params.mb,
            (params.L / 2, 0.0),
            _capsule(params.mb, m.fixed_bar_radius, params.L),
        )
    t = m.platform_half_thickness
    out["platform"] = BodyMass(
        "platform",
        params.mp,
        (0.0, t),
        _box(params.mp, m.platform_half_width(params), m.box_half_depth, t),
    )
    if m.payload > 0:
        moment = 0.4 * m.payload * m.payload_radius**2
        out["payload"] = BodyMass("payload", m.payload, (0.0, 0.0), (moment,) * 3)
    return out

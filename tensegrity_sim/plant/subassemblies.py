"""The robot's sub-assemblies as MJCF: one builder per part of the mechanism.

Each builder adds one part to the dm_control.mjcf tree, at the reference configuration (the
nodes of ``controllers.model.kinematics.nodes``), bottom-up: the base and its rail, the
bar-actuated cross, the intermediate component, the cable-actuated cross, the platform with the
tool, the payload, the springs, the tissue and the cables. ``tensegrity_sim.plant.mjcf
.build_robot`` calls them in turn and adds the physics (options, loop closures, actuators); its
module docstring states the conventions (the x-z plane, hinge axes along -y, slide joints
whose qpos is an absolute length, one ``connect`` closure per cross). Every body's <inertial>
is ``controllers.model.inertia.mass_distribution``'s; geoms are massless visuals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from dm_control import mjcf

from controllers.model import kinematics
from controllers.model.inertia import BodyMass, MassModel, mass_distribution
from controllers.model.loads import Load
from controllers.model.params import Params

__all__ = [
    "BLUE",
    "CABLE",
    "GREEN",
    "GREEN_DARK",
    "GREY",
    "NODE",
    "SPRING",
    "TISSUE_SLIDER_MASS",
    "Assembly",
    "add_bar_cross",
    "add_base",
    "add_cable_cross",
    "add_cables",
    "add_defaults",
    "add_intermediate",
    "add_payload",
    "add_platform",
    "add_springs",
    "add_tissue",
    "assembly",
]

TISSUE_SLIDER_MASS = 0.01  # [kg]: light against the platform, slow enough for the 0.5 ms step

GREEN = (0.20, 0.65, 0.25, 1.0)
GREEN_DARK = (0.10, 0.45, 0.15, 1.0)
BLUE = (0.15, 0.35, 0.85, 1.0)
SPRING = (0.95, 0.60, 0.10, 1.0)
CABLE = (0.05, 0.10, 0.45, 1.0)
GREY = (0.55, 0.55, 0.58, 1.0)
NODE = (0.15, 0.15, 0.15, 1.0)

_AXIS_CCW = (0, -1, 0)  # rotation about -y is counter-clockwise seen from the front camera


@dataclass(frozen=True)
class Assembly:
    """The robot at its reference configuration, and the sites its builders have named.

    Attributes:
        params: Robot parameters.
        mass: Mass figures beyond Table 1.
        bodies: Every body's mass, centre of mass and inertia, by body name.
        q_ref: Assembly configuration [m], shape (4,).
        nodes: The nodes of q_ref [m] (``kinematics.nodes``).
        s: The bar cross's side at q_ref (Eq. 1) [m].
        a: The cable cross's spring length at q_ref (Eq. 2) [m].
        sites: Site elements by node or point name ("a1", "o0", "b4", "a2_tip", ...), filled
            by the builders; the springs, cables and closures end on them.
    """

    params: Params
    mass: MassModel
    bodies: dict[str, BodyMass]
    q_ref: np.ndarray
    nodes: kinematics.Nodes
    s: float
    a: float
    sites: dict[str, mjcf.Element] = field(default_factory=dict)


def assembly(params: Params, mass: MassModel, q_ref: np.ndarray) -> Assembly:
    """The data every builder reads, for the robot assembled at q_ref [m], shape (4,).

    Raises:
        ValueError: if q_ref is not admissible (the crosses could not be assembled there).
    """
    bodies = mass_distribution(params, mass)
    if not kinematics.is_admissible(q_ref, params):
        raise ValueError(f"assembly configuration {q_ref} is not admissible")
    s = kinematics.bar_cross_side(q_ref[0], q_ref[1])
    a = kinematics.cable_cross_spring(q_ref[2], q_ref[3], params.L)
    return Assembly(params, mass, bodies, q_ref, kinematics.nodes(q_ref, params), s, a)


def _quat_ccw(angle: float) -> list[float]:
    """Quaternion of a counter-clockwise rotation by angle [rad] in the paper's plane."""
    return [math.cos(angle / 2), 0.0, -math.sin(angle / 2), 0.0]


def _in_frame(v, angle: float) -> list[float]:
    """Paper-plane vector v expressed in a frame rotated counter-clockwise by angle, as x-z."""
    c, s = math.cos(angle), math.sin(angle)
    return [c * float(v[0]) + s * float(v[1]), 0.0, -s * float(v[0]) + c * float(v[1])]


def _angle(v) -> float:
    return math.atan2(float(v[1]), float(v[0]))


def _inertial(body, bm: BodyMass, anchor_x: float = 0.0) -> None:
    """Write bm as the body's <inertial>; anchor_x: the anchor's x in the body frame [m]."""
    body.add(
        "inertial",
        pos=[anchor_x + bm.com[0], 0.0, bm.com[1]],
        mass=bm.mass,
        diaginertia=list(bm.inertia),
    )


def add_defaults(root: mjcf.RootElement, mm: MassModel) -> None:
    """The default classes: massless, contact-free geoms; bars, rods, rails, nodes, springs
    and cables by class."""
    d = root.default
    d.geom.contype = 0
    d.geom.conaffinity = 0
    d.geom.mass = 0  # geoms are massless visuals; each body's <inertial> holds its mass
    d.site.size = [0.004]
    d.site.rgba = NODE
    for name, rgba, radius in (
        ("bar_b", GREEN, mm.sleeve_radius),
        ("rod_b", GREEN_DARK, mm.rod_radius),
        ("bar_c", BLUE, mm.fixed_bar_radius),
        ("rail", GREY, 0.004),
    ):
        c = d.add("default", dclass=name)
        c.geom.rgba = rgba
        c.geom.size = [radius]
        c.geom.type = "capsule"
    node = d.add("default", dclass="node_body")
    node.geom.type = "sphere"
    node.geom.size = [mm.node_radius]
    node.geom.rgba = NODE
    spring = d.add("default", dclass="spring")
    spring.tendon.width = 0.003
    spring.tendon.rgba = SPRING
    cable = d.add("default", dclass="cable")
    cable.tendon.width = 0.0015
    cable.tendon.rgba = CABLE


def add_base(root: mjcf.RootElement, asm: Assembly) -> mjcf.Element:
    """The fixed base: its rail along x through O0 (site ``o0``); returns the worldbody."""
    wb = root.worldbody
    rail_half = asm.mass.rail_half_width(asm.params)
    wb.add("geom", name="rail_base", dclass="rail", fromto=[-rail_half, 0, 0, rail_half, 0, 0])
    wb.add(
        "geom", name="base", type="box", size=[rail_half, 0.02, 0.01], pos=[0, 0, -0.012], rgba=GREY
    )
    asm.sites["o0"] = wb.add("site", name="o0", pos=[0, 0, 0], rgba=GREY)
    return wb


def _slide_node(asm: Assembly, parent, name: str, x_local: float, z_local: float = 0.0):
    """A node body sliding on its parent's rail (joint ``rail_<name>``, qpos = its x)."""
    body = parent.add("body", name=f"node_{name}", pos=[x_local, 0, z_local])
    body.add("joint", name=f"rail_{name}", type="slide", axis=[1, 0, 0], ref=x_local)
    _inertial(body, asm.bodies[f"node_{name}"])
    body.add("geom", name=f"node_{name}", dclass="node_body")
    asm.sites[name] = body.add("site", name=name)
    return body


def _actuated_bar(asm: Assembly, node_body, idx: int, tip_name: str, start, end):
    """Bar b<idx> from start to end: a sleeve hinged at the node and a rod on a slide whose
    qpos is the absolute bar length; returns (rod body, bar angle [rad])."""
    p = asm.params
    ell = asm.mass.telescope_length(p)
    theta = _angle(end - start)
    rho = float(np.linalg.norm(end - start))
    sleeve = node_body.add("body", name=f"bar_b{idx}_sleeve", quat=_quat_ccw(theta))
    sleeve.add("joint", name=f"hinge_b{idx}", type="hinge", axis=_AXIS_CCW, ref=theta)
    _inertial(sleeve, asm.bodies[f"bar_b{idx}_sleeve"])
    sleeve.add("geom", name=f"bar_b{idx}_sleeve", dclass="bar_b", fromto=[0, 0, 0, ell, 0, 0])
    rod = sleeve.add("body", name=f"bar_b{idx}_rod")
    rod.add("joint", name=f"bar_b{idx}", type="slide", axis=[1, 0, 0], ref=rho, damping=p.damping)
    _inertial(rod, asm.bodies[f"bar_b{idx}_rod"], anchor_x=rho)  # anchored at the tip
    rod.add("geom", name=f"bar_b{idx}_rod", dclass="rod_b", fromto=[rho - ell, 0, 0, rho, 0, 0])
    asm.sites[tip_name] = rod.add("site", name=tip_name, pos=[rho, 0, 0])
    return rod, theta


def add_bar_cross(asm: Assembly, base) -> tuple[mjcf.Element, float]:
    """The bar-actuated cross on the base rail: nodes A1, B1 and the telescopic bars b1
    (A1-B2, tip site ``b2``) and b2 (B1-A2, tip site ``a2_tip``, closed onto A2 later).

    Returns:
        (rod b1, which carries the intermediate component; b1's angle [rad]).
    """
    n = asm.nodes
    a1 = _slide_node(asm, base, "a1", float(n.A1[0]))
    b1 = _slide_node(asm, base, "b1", float(n.B1[0]))
    rod1, th1 = _actuated_bar(asm, a1, 1, "b2", n.A1, n.B2)
    _actuated_bar(asm, b1, 2, "a2_tip", n.B1, n.A2)
    return rod1, th1


def _plate(asm: Assembly, body, name: str, half_width: float, half_thickness: float, rgba,
           rail: str) -> None:  # fmt: skip
    """A plate's box geom resting on the body's frame, and its rail along the frame's x."""
    body.add(
        "geom",
        name=name,
        type="box",
        size=[half_width, asm.mass.box_half_depth, half_thickness],
        pos=[0, 0, half_thickness],
        rgba=rgba,
    )
    body.add("geom", name=rail, dclass="rail", fromto=[-half_width, 0, 0, half_width, 0, 0])


def add_intermediate(asm: Assembly, rod1, th1: float) -> mjcf.Element:
    """The intermediate component hung on rod b1's tip B2: its frame at O_b (the centre of
    its lower rail), horizontal at rest, with node A2 on the lower rail; returns its body."""
    p, n, s = asm.params, asm.nodes, asm.s
    rail_half = asm.mass.rail_half_width(p)
    rho1 = float(asm.q_ref[0])
    off = _in_frame(n.Ob - n.B2, th1)
    mid = rod1.add(
        "body", name="intermediate", pos=[rho1 + off[0], 0, off[2]], quat=_quat_ccw(-th1)
    )
    # Hinge at B2 first, then the slide along the rotated rail: B2 stays on the rail's line.
    mid.add("joint", name="hinge_mid", type="hinge", axis=_AXIS_CCW, pos=[s / 2, 0, 0], ref=-th1)
    mid.add("joint", name="rail_b2", type="slide", axis=[-1, 0, 0], ref=s / 2)
    _inertial(mid, asm.bodies["intermediate"])
    _plate(asm, mid, "intermediate", rail_half, p.lp, (0.35, 0.75, 0.80, 0.55), "rail_mid_lower")
    mid.add(
        "geom",
        name="rail_mid_upper",
        dclass="rail",
        fromto=[-rail_half, 0, 2 * p.lp, rail_half, 0, 2 * p.lp],
    )
    asm.sites["ob"] = mid.add("site", name="ob", pos=[0, 0, 0], rgba=GREY)
    asm.sites["oc"] = mid.add("site", name="oc", pos=[0, 0, 2 * p.lp], rgba=GREY)
    _slide_node(asm, mid, "a2", -s / 2)
    return mid


def _fixed_bar(asm: Assembly, node_body, name: str, start, end):
    """A fixed bar of length L hinged at its node; returns (bar body, its angle [rad])."""
    gamma = _angle(end - start)
    bar = node_body.add("body", name=name, quat=_quat_ccw(gamma))
    bar.add("joint", name=f"hinge_{name}", type="hinge", axis=_AXIS_CCW, ref=gamma)
    _inertial(bar, asm.bodies[name])
    bar.add("geom", name=name, dclass="bar_c", fromto=[0, 0, 0, asm.params.L, 0, 0])
    return bar, gamma


def add_cable_cross(asm: Assembly, mid) -> tuple[mjcf.Element, float]:
    """The cable-actuated cross on the intermediate's upper rail: nodes A3, B3 and the fixed
    bars A3-B4 (tip site ``b4``) and B3-A4 (tip site ``a4_tip``, closed onto A4 later).

    Returns:
        (bar A3-B4, which carries the platform; its angle [rad]).
    """
    p, n, a = asm.params, asm.nodes, asm.a
    a3 = _slide_node(asm, mid, "a3", -a / 2, 2 * p.lp)
    b3 = _slide_node(asm, mid, "b3", a / 2, 2 * p.lp)
    bar_c1, g1 = _fixed_bar(asm, a3, "bar_c1", n.A3, n.B4)
    bar_c2, _ = _fixed_bar(asm, b3, "bar_c2", n.B3, n.A4)
    asm.sites["b4"] = bar_c1.add("site", name="b4", pos=[p.L, 0, 0])
    asm.sites["a4_tip"] = bar_c2.add("site", name="a4_tip", pos=[p.L, 0, 0])
    return bar_c1, g1


def add_platform(asm: Assembly, bar_c1, g1: float) -> mjcf.Element:
    """The end-effector platform hung on bar A3-B4's tip B4, its rail centre O_m (site
    ``om``), the tool along its normal (site ``tool_tip``) and node A4; returns its body."""
    p, n, mm, a = asm.params, asm.nodes, asm.mass, asm.a
    plat_half = mm.platform_half_width(p)
    plat_t = mm.platform_half_thickness
    off = _in_frame(n.Om - n.B4, g1)
    plat = bar_c1.add("body", name="platform", pos=[p.L + off[0], 0, off[2]], quat=_quat_ccw(-g1))
    plat.add(
        "joint", name="hinge_platform", type="hinge", axis=_AXIS_CCW, pos=[a / 2, 0, 0], ref=-g1
    )
    plat.add("joint", name="rail_b4", type="slide", axis=[-1, 0, 0], ref=a / 2)
    _inertial(plat, asm.bodies["platform"])
    _plate(asm, plat, "platform", plat_half, plat_t, (0.30, 0.45, 0.95, 0.6), "rail_platform")
    om = plat.add("site", name="om", pos=[0, 0, 0], rgba=(0.9, 0.1, 0.1, 1), size=[0.006])
    asm.sites["om"] = om
    plat.add("site", name="tool_tip", pos=[0, 0, 0.3], rgba=(0.9, 0.1, 0.1, 1))
    plat.add(
        "geom",
        name="tool",
        type="capsule",
        size=[0.002],
        fromto=[0, 0, 0, 0, 0, 0.3],
        mass=0,
        rgba=(0.9, 0.1, 0.1, 0.5),
    )
    _slide_node(asm, plat, "a4", -a / 2)
    return plat


def add_payload(asm: Assembly, plat, load: Load) -> None:
    """The payload body at O_m, when the mass table has one or the load acts at the tool."""
    if "payload" in asm.bodies or load.has_tool_load:
        # fixed to the platform, centre of mass at O_m: xfrc_applied on it acts at O_m
        pay = plat.add("body", name="payload")
        pm = asm.bodies.get("payload", BodyMass("payload", 0.0, (0.0, 0.0), (0.0, 0.0, 0.0)))
        _inertial(pay, pm)
        if pm.mass > 0:
            pay.add(
                "geom", name="payload", type="sphere", size=[asm.mass.payload_radius],
                rgba=(0.6, 0.3, 0.1, 0.6),
            )  # fmt: skip


def _tendon(root, asm: Assembly, name, ends, stiffness, length, damping, dclass):
    t = root.tendon.add(
        "spatial",
        name=name,
        dclass=dclass,
        stiffness=stiffness,
        springlength=length,
        damping=damping,
    )
    for e in ends:
        t.add("site", site=asm.sites[e])
    return t


def add_springs(root: mjcf.RootElement, asm: Assembly) -> None:
    """The springs as spatial tendons: each cross's bottom and top side as two halves (2K,
    l0/2, 2c) meeting at the rail centre, and the bar cross's left and right sides (K, l0b, c).
    """
    p = asm.params
    K, c = p.K, p.damping
    for cross, (left, centre, right, l0) in {
        "b_bottom": ("a1", "o0", "b1", p.l0b),
        "b_top": ("a2", "ob", "b2", p.l0b),
        "c_bottom": ("a3", "oc", "b3", p.l0c),
        "c_top": ("a4", "om", "b4", p.l0c),
    }.items():
        _tendon(root, asm, f"spring_{cross}_left", (left, centre), 2 * K, l0 / 2, 2 * c, "spring")
        _tendon(root, asm, f"spring_{cross}_right", (centre, right), 2 * K, l0 / 2, 2 * c, "spring")
    _tendon(root, asm, "spring_b_left", ("a1", "a2"), K, p.l0b, c, "spring")
    _tendon(root, asm, "spring_b_right", ("b1", "b2"), K, p.l0b, c, "spring")


def add_tissue(root: mjcf.RootElement, asm: Assembly, plat, load: Load) -> None:
    """The load's tissue, if any: a slider on the tool axis and a zero-length spring tendon
    from it to the anchor (a world site)."""
    if not load.has_tissue:
        return
    # a light slider on the tool axis (the platform normal), weightless (gravcomp): the
    # zero-length tissue tendon pulls it to the axis point nearest the anchor, so the
    # platform feels k d perpendicular to the axis, nothing along it
    slider = plat.add("body", name="tissue_slider", gravcomp=1)
    slider.add("joint", name="tissue_slide", type="slide", axis=[0, 0, 1], damping=0.1)
    slider.add("inertial", pos=[0, 0, 0], mass=TISSUE_SLIDER_MASS,
               diaginertia=[1e-8, 1e-8, 1e-8])  # fmt: skip
    asm.sites["tool_contact"] = slider.add("site", name="tool_contact")
    asm.sites["tissue_anchor"] = root.worldbody.add(
        "site", name="tissue_anchor", pos=[load.anchor[0], 0, load.anchor[1]], rgba=GREY
    )
    _tendon(root, asm, "tissue", ("tool_contact", "tissue_anchor"), load.tissue_stiffness, 0.0,
            load.tissue_damping, "cable")  # fmt: skip


def add_cables(root: mjcf.RootElement, asm: Assembly) -> None:
    """The actuated cables c1 (A3-A4) and c2 (B3-B4) as spatial tendons."""
    for name, ends in (("cable_c1", ("a3", "a4")), ("cable_c2", ("b3", "b4"))):
        t = root.tendon.add("spatial", name=name, dclass="cable")
        for e in ends:
            t.add("site", site=asm.sites[e])

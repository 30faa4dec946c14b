"""The robot's sub-assemblies as MJCF: one builder per part of the mechanism.

Each builder adds one part to the dm_control.mjcf tree, at the reference configuration (the
nodes of ``controllers.model.kinematics.nodes`` for the paper's robot, of
``controllers.model.stack_kinematics.nodes`` for any stack), bottom-up: the base and its rail,
then stage by stage a cross (bar-actuated: ``add_bar_cross``; cable-actuated:
``add_cable_cross``) and the part above it (an intermediate component, or the platform with the
tool), then the payload, the springs, the tissue and the cables. ``tensegrity_sim.plant.mjcf
.build_robot`` calls them in turn and adds the physics (options, loop closures, actuators); its
module docstring states the conventions (the x-z plane, hinge axes along -y, slide joints
whose qpos is an absolute length, one ``connect`` closure per cross). Every body's <inertial>
is ``controllers.model.stack_inertia.stack_mass_distribution``'s; geoms are massless visuals.
Every name is ``controllers.model.stack_names``'s: the paper's robot keeps its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from dm_control import mjcf

from controllers.model import kinematics, stack_kinematics, stack_statics
from controllers.model.inertia import BodyMass, MassModel
from controllers.model.loads import Load
from controllers.model.stack import Robot, Stack, as_stack
from controllers.model.stack_inertia import stack_mass_distribution
from controllers.model.stack_kinematics import StageNodes
from controllers.model.stack_names import StageNames, stage_names

__all__ = [
    "BLUE",
    "CABLE",
    "GREEN",
    "GREEN_DARK",
    "GREY",
    "NODE",
    "SPRING",
    "Assembly",
    "add_bar_cable_cross",
    "add_bar_cross",
    "add_base",
    "add_cable_cross",
    "add_component",
    "add_defaults",
    "add_intermediate",
    "add_payload",
    "add_platform",
    "assembly",
]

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
        stack: The robot as a stack (the paper's: ``Stack.from_params``, the same values).
        mass: Mass figures beyond the robot's own.
        bodies: Every body's mass, centre of mass and inertia, by body name.
        q_ref: Assembly configuration [m], shape (2N,).
        stages: Each stage's nodes, rail centres, rail angles and side at q_ref.
        names: Each stage's part names (``controllers.model.stack_names``).
        sites: Site elements by name ("a1", "o0", "b4", "a2_tip", ...), filled by the
            builders; the springs, cables and closures end on them.
    """

    stack: Stack
    mass: MassModel
    bodies: dict[str, BodyMass]
    q_ref: np.ndarray
    stages: tuple[StageNodes, ...]
    names: tuple[StageNames, ...]
    sites: dict[str, mjcf.Element] = field(default_factory=dict)


def _paper_stages(q: np.ndarray, robot) -> tuple[StageNodes, ...]:
    """The paper robot's two crosses from its closed form (``kinematics.nodes``), so that its
    model keeps its bits (``models/``)."""
    n = kinematics.nodes(q, robot)
    s = kinematics.bar_cross_side(q[0], q[1])
    a = kinematics.cable_cross_spring(q[2], q[3], robot.L)
    phi = _angle(n.B4 - n.A4)
    return (StageNodes(n.A1, n.B1, n.A2, n.B2, n.O0, n.Ob, 0.0, 0.0, s),
            StageNodes(n.A3, n.B3, n.A4, n.B4, n.Oc, n.Om, 0.0, phi, a))  # fmt: skip


def assembly(robot: Robot, mass: MassModel, q_ref: np.ndarray) -> Assembly:
    """The data every builder reads, for the robot assembled at q_ref [m], shape (2N,).

    Raises:
        ValueError: if q_ref is not admissible (the crosses could not be assembled there).
    """
    stack = as_stack(robot)
    if isinstance(robot, Stack):
        ok = stack_statics.is_admissible(q_ref, stack)
    else:
        ok = kinematics.is_admissible(q_ref, robot)
    if not ok:
        raise ValueError(f"assembly configuration {q_ref} is not admissible")
    stages = (stack_kinematics.nodes(q_ref, stack) if isinstance(robot, Stack)
              else _paper_stages(q_ref, robot))  # fmt: skip
    bodies = stack_mass_distribution(robot, mass)
    return Assembly(stack, mass, bodies, q_ref, stages, stage_names(robot))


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
    rail_half = asm.stack.stages[0].rail_half_width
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


def _bottom_nodes(asm: Assembly, k: int, below) -> tuple[mjcf.Element, mjcf.Element]:
    """Stage k's bottom nodes A_bot, B_bot on the rail below: the base's (z = 0) or the upper
    rail of the component below (z = 2 lp), at -side/2 and +side/2 of its centre."""
    g, nm = asm.stages[k], asm.names[k]
    z = 0.0 if k == 0 else 2 * asm.stack.intermediates[k - 1].lp
    return (_slide_node(asm, below, nm.a_bot, -g.side / 2, z),
            _slide_node(asm, below, nm.b_bot, g.side / 2, z))  # fmt: skip


def _actuated_bar(asm: Assembly, k: int, i: int, node_body, tip_name: str, start, end):
    """Stage k's bar i (0 or 1) from start to end: a sleeve hinged at the node and a rod on
    a slide whose qpos is the absolute bar length; returns (rod body, bar angle [rad])."""
    st, nm = asm.stack.stages[k], asm.names[k]
    ell = asm.mass.telescope_ratio * st.rho_min
    theta = _angle(end - start)
    rel = theta - asm.stages[k].theta_bot  # in the frame of the rail below
    rho = float(np.linalg.norm(end - start))
    bar = nm.bars[i]
    sleeve = node_body.add("body", name=f"{bar}_sleeve", quat=_quat_ccw(rel))
    sleeve.add("joint", name=nm.hinges[i], type="hinge", axis=_AXIS_CCW, ref=rel)
    _inertial(sleeve, asm.bodies[f"{bar}_sleeve"])
    sleeve.add("geom", name=f"{bar}_sleeve", dclass="bar_b", fromto=[0, 0, 0, ell, 0, 0])
    rod = sleeve.add("body", name=f"{bar}_rod")
    rod.add("joint", name=nm.drives[i], type="slide", axis=[1, 0, 0], ref=rho,
            damping=st.damping)  # fmt: skip
    _inertial(rod, asm.bodies[f"{bar}_rod"], anchor_x=rho)  # anchored at the tip
    rod.add("geom", name=f"{bar}_rod", dclass="rod_b", fromto=[rho - ell, 0, 0, rho, 0, 0])
    asm.sites[tip_name] = rod.add("site", name=tip_name, pos=[rho, 0, 0])
    return rod, theta


def add_bar_cross(asm: Assembly, k: int, below) -> tuple[mjcf.Element, float]:
    """Stage k's bar-actuated cross on the rail below: nodes A_bot, B_bot and the telescopic
    bars 1 (A_bot-B_top, tip site ``b_top``) and 2 (B_bot-A_top, tip site ``a_tip``, closed
    onto A_top later).

    Returns:
        (rod 1, which carries the part above; bar 1's angle [rad]).
    """
    g, nm = asm.stages[k], asm.names[k]
    a1, b1 = _bottom_nodes(asm, k, below)
    rod1, th1 = _actuated_bar(asm, k, 0, a1, nm.b_top, g.A_bot, g.B_top)
    _actuated_bar(asm, k, 1, b1, nm.a_tip, g.B_bot, g.A_top)
    return rod1, th1


def _fixed_bar(asm: Assembly, k: int, i: int, node_body, start, end):
    """Stage k's fixed bar i of length L hinged at its node; returns (bar body, its angle)."""
    nm, L = asm.names[k], asm.stack.stages[k].L
    gamma = _angle(end - start)
    rel = gamma - asm.stages[k].theta_bot
    bar = node_body.add("body", name=nm.bars[i], quat=_quat_ccw(rel))
    bar.add("joint", name=nm.hinges[i], type="hinge", axis=_AXIS_CCW, ref=rel)
    _inertial(bar, asm.bodies[nm.bars[i]])
    bar.add("geom", name=nm.bars[i], dclass="bar_c", fromto=[0, 0, 0, L, 0, 0])
    return bar, gamma


def add_cable_cross(asm: Assembly, k: int, below) -> tuple[mjcf.Element, float]:
    """Stage k's cable-actuated cross on the rail below: nodes A_bot, B_bot and the fixed
    bars A_bot-B_top (tip site ``b_top``) and B_bot-A_top (tip site ``a_tip``, closed onto
    A_top later).

    Returns:
        (bar 1, which carries the part above; its angle [rad]).
    """
    g, nm, L = asm.stages[k], asm.names[k], asm.stack.stages[k].L
    a3, b3 = _bottom_nodes(asm, k, below)
    bar1, g1 = _fixed_bar(asm, k, 0, a3, g.A_bot, g.B_top)
    bar2, _ = _fixed_bar(asm, k, 1, b3, g.B_bot, g.A_top)
    asm.sites[nm.b_top] = bar1.add("site", name=nm.b_top, pos=[L, 0, 0])
    asm.sites[nm.a_tip] = bar2.add("site", name=nm.a_tip, pos=[L, 0, 0])
    return bar1, g1


def add_bar_cable_cross(asm: Assembly, k: int, below) -> tuple[mjcf.Element, float]:
    """Stage k's cross, of its actuation (``add_bar_cross`` or ``add_cable_cross``)."""
    build = add_cable_cross if asm.stack.stages[k].is_cables else add_bar_cross
    return build(asm, k, below)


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


def _hang(asm: Assembly, k: int, carrier, angle: float) -> mjcf.Element:
    """The part above stage k hung on its bar 1's tip B_top: its frame at O_top (the centre of
    its lower rail, at the stage's top angle), a hinge at B_top, then a slide along the rotated
    rail (B_top stays on the rail's line); returns its body."""
    g, nm, st = asm.stages[k], asm.names[k], asm.stack.stages[k]
    tip = st.L if st.is_cables else float(asm.q_ref[2 * k])
    off = _in_frame(g.O_top - g.B_top, angle)
    rel = g.theta_top - angle
    body = carrier.add("body", name=nm.component, pos=[tip + off[0], 0, off[2]],
                       quat=_quat_ccw(rel))  # fmt: skip
    body.add("joint", name=nm.component_hinge, type="hinge", axis=_AXIS_CCW,
             pos=[g.side / 2, 0, 0], ref=rel)  # fmt: skip
    body.add("joint", name=f"rail_{nm.b_top}", type="slide", axis=[-1, 0, 0], ref=g.side / 2)
    _inertial(body, asm.bodies[nm.component])
    return body


def add_intermediate(asm: Assembly, k: int, carrier, angle: float) -> mjcf.Element:
    """The intermediate component above stage k (0-based, not the top one), hung on bar 1's
    tip: node A_top on its lower rail, stage k + 1's rail 2 lp above; returns its body."""
    nm, lp = asm.names[k], asm.stack.intermediates[k].lp
    rail_half = asm.stack.component_half_width(k)
    mid = _hang(asm, k, carrier, angle)
    _plate(asm, mid, nm.box, rail_half, lp, (0.35, 0.75, 0.80, 0.55), nm.rail_lower)
    mid.add(
        "geom",
        name=nm.rail_upper,
        dclass="rail",
        fromto=[-rail_half, 0, 2 * lp, rail_half, 0, 2 * lp],
    )
    upper = asm.names[k + 1].o_bot
    asm.sites[nm.o_top] = mid.add("site", name=nm.o_top, pos=[0, 0, 0], rgba=GREY)
    asm.sites[upper] = mid.add("site", name=upper, pos=[0, 0, 2 * lp], rgba=GREY)
    _slide_node(asm, mid, nm.a_top, -asm.stages[k].side / 2)
    return mid


def add_platform(asm: Assembly, carrier, angle: float) -> mjcf.Element:
    """The end-effector platform on the top stage, hung on its bar 1's tip B_top: its rail
    centre O_m (site ``om``), the tool along its normal (site ``tool_tip``) and node A_top;
    returns its body."""
    k = asm.stack.n_stages - 1
    nm = asm.names[k]
    plat_half = asm.stack.component_half_width(k)
    plat_t = asm.stack.platform.half_thickness
    plat = _hang(asm, k, carrier, angle)
    _plate(asm, plat, nm.box, plat_half, plat_t, (0.30, 0.45, 0.95, 0.6), nm.rail_lower)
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
    _slide_node(asm, plat, nm.a_top, -asm.stages[k].side / 2)
    return plat


def add_component(asm: Assembly, k: int, carrier, angle: float) -> mjcf.Element:
    """The part above stage k: an intermediate component, or the platform on the top stage."""
    if k == asm.stack.n_stages - 1:
        return add_platform(asm, carrier, angle)
    return add_intermediate(asm, k, carrier, angle)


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

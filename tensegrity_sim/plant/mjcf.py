"""Generate the MuJoCo model of the manipulator from Params with dm_control.mjcf.

The mechanism is planar, in MuJoCo's x-z plane (z = the paper's y); hinge axes point along -y
so positive angles are counter-clockwise seen from the front camera. Each cross is a kinematic
tree closed by one ``connect`` equality:

* A1 and B1 slide on the base rail; bar b1 (A1-B2) and bar b2 (B1-A2) are a sleeve hinged at
  the node and a rod on a slide joint whose qpos is the absolute bar length. The intermediate
  component hangs on rod b1's tip B2 (hinge + slide: B2 slides on its lower rail); A2 slides on
  that rail and is connected to rod b2's tip.
* A3 and B3 slide on the intermediate's upper rail; fixed bar A3-B4 carries the platform (hinge
  + slide at B4) on which A4 slides; bar B3-A4's tip is connected to A4.

Springs are spatial tendons; the bottom and top sides of each cross are the paper's two halves
(2K, l0/2) meeting at the rail centres O0, O_b, O_c, O_m. Cables are tendons driven by position
actuators clamped to pull only. The model is assembled at a reference configuration (the
centre of the joint box unless told) so that connect sites coincide at qpos0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from dm_control import mjcf  # the package __init__ has set MUJOCO_GL (dm_control probes GL)
from lxml import etree

from controllers.model import kinematics
from controllers.model.dynamics import ServoGains
from controllers.model.inertia import BodyMass, MassModel, mass_distribution
from controllers.model.loads import GRAVITY, Load
from controllers.model.params import Params

__all__ = [
    "ModelOptions",
    "build_robot",
    "reference_q",
    "robot_xml",
    "scene_xml",
    "write_models",
]

ROBOT_FILE = "tensegrity.xml"
TISSUE_SLIDER_MASS = 0.01  # [kg]: light against the platform, slow enough for the 0.5 ms step
SCENE_FILE = "scene.xml"


@dataclass(frozen=True)
class ModelOptions:
    """Numerical settings of the generated model (the physics, not the robot).

    Attributes:
        timestep: Physics time step [s].
        gravity: Whether gravity (-9.81 m/s^2 along the paper's -y) acts; off in the paper.
        kp_bar: Stiffness of the bar position servos [N/m].
        kp_cable: Stiffness of the cable length servos [N/m].
        cable_force_max: Largest pulling force of a cable servo [N].
        bar_force_max: Largest force of a bar servo, either way [N].
        kv_bar: Velocity gain of the bar position servos [N s/m].
        kv_cable: Velocity gain of the cable length servos [N s/m].

    The servo gains' defaults are ``controllers.model.dynamics.ServoGains()``, which the analytic
    dynamics model uses too; the bodies' masses are ``controllers.model.inertia``'s.
    """

    timestep: float = 5e-4
    gravity: bool = False
    kp_bar: float = ServoGains.kp_bar
    kp_cable: float = ServoGains.kp_cable
    cable_force_max: float = 200.0
    bar_force_max: float = 200.0
    kv_bar: float = ServoGains.kv_bar
    kv_cable: float = ServoGains.kv_cable


GREEN = (0.20, 0.65, 0.25, 1.0)
GREEN_DARK = (0.10, 0.45, 0.15, 1.0)
BLUE = (0.15, 0.35, 0.85, 1.0)
SPRING = (0.95, 0.60, 0.10, 1.0)
CABLE = (0.05, 0.10, 0.45, 1.0)
GREY = (0.55, 0.55, 0.58, 1.0)
NODE = (0.15, 0.15, 0.15, 1.0)

_AXIS_CCW = (0, -1, 0)  # rotation about -y is counter-clockwise seen from the front camera


def reference_q(params: Params) -> np.ndarray:
    """Centre of the joint box [m], shape (4,): the configuration the model is assembled in."""
    return 0.5 * (np.asarray(params.q_min) + np.asarray(params.q_max))


def _xz(p) -> list[float]:
    return [float(p[0]), 0.0, float(p[1])]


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


def build_robot(
    params: Params | None = None,
    options: ModelOptions | None = None,
    q_ref: np.ndarray | None = None,
    mass: MassModel | None = None,
    load: Load | None = None,
) -> mjcf.RootElement:
    """Build the robot's MJCF model.

    Args:
        params: Robot parameters (Table 1 by default).
        options: Numerical settings.
        q_ref: Assembly configuration [m], shape (4,); the joint-box centre by default.
        mass: Mass figures beyond Table 1 (``MassModel()`` by default); every body's
            <inertial> comes from ``controllers.model.inertia.mass_distribution`` (a payload too).
        load: Gravity and tool loads (``controllers.model.loads``); None: none, and gravity as
            ``options.gravity`` says (-9.81 m/s^2 along the paper's -y). A load's gravity
            replaces options.gravity; its constant force and torque act on the ``payload``
            body at O_m (``Plant`` writes them to xfrc_applied); its tissue is a zero-length
            spring tendon from a slider on the tool axis to the anchor.

    Returns:
        The dm_control.mjcf root element of the robot.
    """
    p = params or Params()
    o = options or ModelOptions()
    mm = mass or MassModel()
    bodies = mass_distribution(p, mm)
    q_ref = reference_q(p) if q_ref is None else np.asarray(q_ref, dtype=float)
    if not kinematics.is_admissible(q_ref, p):
        raise ValueError(f"assembly configuration {q_ref} is not admissible")
    n = kinematics.nodes(q_ref, p)
    s = kinematics.bar_cross_side(q_ref[0], q_ref[1])
    a = kinematics.cable_cross_spring(q_ref[2], q_ref[3], p.L)

    root = mjcf.RootElement(model="tensegrity")
    root.compiler.angle = "radian"
    root.compiler.autolimits = True
    root.option.timestep = o.timestep
    root.option.integrator = "implicitfast"
    if load is not None:
        root.option.gravity = [load.gravity[0], 0, load.gravity[1]]
    else:
        root.option.gravity = [0, 0, -GRAVITY] if o.gravity else [0, 0, 0]
    root.option.flag.contact = "disable"
    root.visual.__getattr__("global").offwidth = 1920
    root.visual.__getattr__("global").offheight = 1080
    root.visual.headlight.ambient = [0.35, 0.35, 0.35]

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

    wb = root.worldbody
    rail_half = mm.rail_half_width(p)
    wb.add("geom", name="rail_base", dclass="rail", fromto=[-rail_half, 0, 0, rail_half, 0, 0])
    wb.add(
        "geom", name="base", type="box", size=[rail_half, 0.02, 0.01], pos=[0, 0, -0.012], rgba=GREY
    )
    site_o0 = wb.add("site", name="o0", pos=[0, 0, 0], rgba=GREY)

    # --- bar-actuated cross -------------------------------------------------------------
    sites = {"o0": site_o0}

    def slide_node(parent, name, x_local, z_local=0.0):
        body = parent.add("body", name=f"node_{name}", pos=[x_local, 0, z_local])
        body.add("joint", name=f"rail_{name}", type="slide", axis=[1, 0, 0], ref=x_local)
        _inertial(body, bodies[f"node_{name}"])
        body.add("geom", name=f"node_{name}", dclass="node_body")
        sites[name] = body.add("site", name=name)
        return body

    ell = mm.telescope_length(p)

    def actuated_bar(node_body, idx, tip_name, start, end):
        theta = _angle(end - start)
        rho = float(np.linalg.norm(end - start))
        sleeve = node_body.add("body", name=f"bar_b{idx}_sleeve", quat=_quat_ccw(theta))
        sleeve.add("joint", name=f"hinge_b{idx}", type="hinge", axis=_AXIS_CCW, ref=theta)
        _inertial(sleeve, bodies[f"bar_b{idx}_sleeve"])
        sleeve.add(
            "geom",
            name=f"bar_b{idx}_sleeve",
            dclass="bar_b",
            fromto=[0, 0, 0, ell, 0, 0],
        )
        rod = sleeve.add("body", name=f"bar_b{idx}_rod")
        rod.add(
            "joint", name=f"bar_b{idx}", type="slide", axis=[1, 0, 0], ref=rho, damping=p.damping
        )
        _inertial(rod, bodies[f"bar_b{idx}_rod"], anchor_x=rho)  # anchored at the tip
        rod.add(
            "geom",
            name=f"bar_b{idx}_rod",
            dclass="rod_b",
            fromto=[rho - ell, 0, 0, rho, 0, 0],
        )
        sites[tip_name] = rod.add("site", name=tip_name, pos=[rho, 0, 0])
        return rod, theta

    a1 = slide_node(wb, "a1", float(n.A1[0]))
    b1 = slide_node(wb, "b1", float(n.B1[0]))
    rod1, th1 = actuated_bar(a1, 1, "b2", n.A1, n.B2)
    _, _ = actuated_bar(b1, 2, "a2_tip", n.B1, n.A2)

    # The intermediate component: frame at O_b (centre of its lower rail), horizontal at rest.
    rho1 = float(q_ref[0])
    off = _in_frame(n.Ob - n.B2, th1)
    mid = rod1.add(
        "body", name="intermediate", pos=[rho1 + off[0], 0, off[2]], quat=_quat_ccw(-th1)
    )
    # Hinge at B2 first, then the slide along the rotated rail: B2 stays on the rail's line.
    mid.add("joint", name="hinge_mid", type="hinge", axis=_AXIS_CCW, pos=[s / 2, 0, 0], ref=-th1)
    mid.add("joint", name="rail_b2", type="slide", axis=[-1, 0, 0], ref=s / 2)
    _inertial(mid, bodies["intermediate"])
    mid.add(
        "geom",
        name="intermediate",
        type="box",
        size=[rail_half, mm.box_half_depth, p.lp],
        pos=[0, 0, p.lp],
        rgba=(0.35, 0.75, 0.80, 0.55),
    )
    mid.add(
        "geom", name="rail_mid_lower", dclass="rail", fromto=[-rail_half, 0, 0, rail_half, 0, 0]
    )
    mid.add(
        "geom",
        name="rail_mid_upper",
        dclass="rail",
        fromto=[-rail_half, 0, 2 * p.lp, rail_half, 0, 2 * p.lp],
    )
    sites["ob"] = mid.add("site", name="ob", pos=[0, 0, 0], rgba=GREY)
    sites["oc"] = mid.add("site", name="oc", pos=[0, 0, 2 * p.lp], rgba=GREY)
    slide_node(mid, "a2", -s / 2)

    # --- cable-actuated cross -----------------------------------------------------------
    a3 = slide_node(mid, "a3", -a / 2, 2 * p.lp)
    b3 = slide_node(mid, "b3", a / 2, 2 * p.lp)

    def fixed_bar(node_body, name, start, end):
        gamma = _angle(end - start)
        bar = node_body.add("body", name=name, quat=_quat_ccw(gamma))
        bar.add("joint", name=f"hinge_{name}", type="hinge", axis=_AXIS_CCW, ref=gamma)
        _inertial(bar, bodies[name])
        bar.add("geom", name=name, dclass="bar_c", fromto=[0, 0, 0, p.L, 0, 0])
        return bar, gamma

    bar_c1, g1 = fixed_bar(a3, "bar_c1", n.A3, n.B4)
    bar_c2, _ = fixed_bar(b3, "bar_c2", n.B3, n.A4)
    sites["b4"] = bar_c1.add("site", name="b4", pos=[p.L, 0, 0])
    sites["a4_tip"] = bar_c2.add("site", name="a4_tip", pos=[p.L, 0, 0])

    plat_half = mm.platform_half_width(p)
    plat_t = mm.platform_half_thickness
    off = _in_frame(n.Om - n.B4, g1)
    plat = bar_c1.add("body", name="platform", pos=[p.L + off[0], 0, off[2]], quat=_quat_ccw(-g1))
    plat.add(
        "joint", name="hinge_platform", type="hinge", axis=_AXIS_CCW, pos=[a / 2, 0, 0], ref=-g1
    )
    plat.add("joint", name="rail_b4", type="slide", axis=[-1, 0, 0], ref=a / 2)
    _inertial(plat, bodies["platform"])
    plat.add(
        "geom",
        name="platform",
        type="box",
        size=[plat_half, mm.box_half_depth, plat_t],
        pos=[0, 0, plat_t],
        rgba=(0.30, 0.45, 0.95, 0.6),
    )
    plat.add(
        "geom", name="rail_platform", dclass="rail", fromto=[-plat_half, 0, 0, plat_half, 0, 0]
    )
    sites["om"] = plat.add("site", name="om", pos=[0, 0, 0], rgba=(0.9, 0.1, 0.1, 1), size=[0.006])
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
    slide_node(plat, "a4", -a / 2)
    ld = load or Load()
    if "payload" in bodies or ld.has_tool_load:
        # fixed to the platform, centre of mass at O_m: xfrc_applied on it acts at O_m
        pay = plat.add("body", name="payload")
        pm = bodies.get("payload", BodyMass("payload", 0.0, (0.0, 0.0), (0.0, 0.0, 0.0)))
        _inertial(pay, pm)
        if pm.mass > 0:
            pay.add(
                "geom", name="payload", type="sphere", size=[mm.payload_radius],
                rgba=(0.6, 0.3, 0.1, 0.6),
            )  # fmt: skip
    if ld.has_tissue:
        # a light slider on the tool axis (the platform normal), weightless (gravcomp): the
        # zero-length tissue tendon pulls it to the axis point nearest the anchor, so the
        # platform feels k d perpendicular to the axis, nothing along it
        slider = plat.add("body", name="tissue_slider", gravcomp=1)
        slider.add("joint", name="tissue_slide", type="slide", axis=[0, 0, 1], damping=0.1)
        slider.add("inertial", pos=[0, 0, 0], mass=TISSUE_SLIDER_MASS,
                   diaginertia=[1e-8, 1e-8, 1e-8])  # fmt: skip
        sites["tool_contact"] = slider.add("site", name="tool_contact")
        sites["tissue_anchor"] = wb.add(
            "site", name="tissue_anchor", pos=[ld.anchor[0], 0, ld.anchor[1]], rgba=GREY
        )

    # --- springs and cables -------------------------------------------------------------
    K, c = p.K, p.damping

    def tendon(name, ends, stiffness, length, damping, dclass):
        t = root.tendon.add(
            "spatial",
            name=name,
            dclass=dclass,
            stiffness=stiffness,
            springlength=length,
            damping=damping,
        )
        for e in ends:
            t.add("site", site=sites[e])
        return t

    for cross, (left, centre, right, l0) in {
        "b_bottom": ("a1", "o0", "b1", p.l0b),
        "b_top": ("a2", "ob", "b2", p.l0b),
        "c_bottom": ("a3", "oc", "b3", p.l0c),
        "c_top": ("a4", "om", "b4", p.l0c),
    }.items():
        tendon(f"spring_{cross}_left", (left, centre), 2 * K, l0 / 2, 2 * c, "spring")
        tendon(f"spring_{cross}_right", (centre, right), 2 * K, l0 / 2, 2 * c, "spring")
    tendon("spring_b_left", ("a1", "a2"), K, p.l0b, c, "spring")
    tendon("spring_b_right", ("b1", "b2"), K, p.l0b, c, "spring")
    if ld.has_tissue:
        tendon("tissue", ("tool_contact", "tissue_anchor"), ld.tissue_stiffness, 0.0,
               ld.tissue_damping, "cable")  # fmt: skip
    root.tendon.add("spatial", name="cable_c1", dclass="cable").add("site", site=sites["a3"])
    root.tendon.spatial["cable_c1"].add("site", site=sites["a4"])
    root.tendon.add("spatial", name="cable_c2", dclass="cable").add("site", site=sites["b3"])
    root.tendon.spatial["cable_c2"].add("site", site=sites["b4"])

    # --- loop closures and actuators ----------------------------------------------------
    solref = [2 * o.timestep, 1.0]
    solimp = [0.999, 0.9999, 0.001, 0.5, 2]
    root.equality.add(
        "connect",
        name="close_a2",
        site1=sites["a2_tip"],
        site2=sites["a2"],
        solref=solref,
        solimp=solimp,
    )
    root.equality.add(
        "connect",
        name="close_a4",
        site1=sites["a4_tip"],
        site2=sites["a4"],
        solref=solref,
        solimp=solimp,
    )
    for i in (1, 2):
        act = root.actuator.add(
            "position",
            name=f"act_b{i}",
            joint=f"bar_b{i}",
            kp=o.kp_bar,
            ctrlrange=[p.rho_b_min, p.rho_b_max],
        )
        if o.kv_bar:
            act.kv = o.kv_bar
        if o.bar_force_max:
            act.forcerange = [-o.bar_force_max, o.bar_force_max]
    for i in (1, 2):
        act = root.actuator.add(
            "position",
            name=f"act_c{i}",
            tendon=f"cable_c{i}",
            kp=o.kp_cable,
            ctrlrange=[p.rho_c_min, p.rho_c_max],
            forcerange=[-o.cable_force_max, 0.0],
        )
        if o.kv_cable:
            act.kv = o.kv_cable
    return root


# Why each tuned value is what it is; written into the XML next to the element it concerns.
def _comments(p: Params, o: ModelOptions, mm: MassModel) -> dict[tuple[str, str | None], str]:
    dt = o.timestep
    return {
        ("option", None): (
            f" timestep {dt:g} s: kp and the tendon springs/dampers between light nodes are "
            "integrated explicitly; 1 ms oscillated for ever in some configurations, 0.5 ms "
            "settles (measured by settling the plant). implicitfast: joint damping implicit. "
        ),
        ("flag", None): " contacts off: the bars of a Snelson cross cross each other ",
        ("connect", "close_a2"): (
            f" solref ({2 * dt:g}, 1) = (2 timestep, critical) and solimp 0.999..0.9999: with "
            "the defaults the loop closures sag by centimetres under ~30 N spring loads "
        ),
        ("position", "act_b1"): (
            f" kp {o.kp_bar:g} N/m: bar compression is at most ~60 N, i.e. < 0.6 mm servo "
            "compliance; the controllers feed back measured lengths, not commands. "
            f"kv {o.kv_bar:g} N s/m (about critical for the 0.125 kg rod) and a "
            f"{o.bar_force_max:g} N force limit (4x the static loads): without them a 10 mm "
            "set-point step threw the cable cross onto its mirror branch "
        ),
        ("position", "act_c1"): (
            f" kp {o.kp_cable:g} N/m: stiff length servo; forcerange [-{o.cable_force_max:g}, 0] "
            "N makes the cable pull only (a slack cable exerts no force) and bounds the pull "
            f"of a set-point step; kv {o.kv_cable:g} N s/m damps the servo while it pulls "
        ),
        ("default", "node_body"): (
            f" node bodies: {mm.node_mass:g} kg each (small, stated; the paper's nodes are "
            "massless) sliding on rails: removes the zero-stiffness rigid rotations "
        ),
        ("body", "node_a1"): (
            " every body's <inertial> is controllers.model.inertia.mass_distribution (geoms are "
            "massless visuals); the analytic dynamics model reads the same table "
        ),
        ("spatial", "spring_b_bottom_left"): (
            f" half springs: stiffness 2K = {2 * p.K:g} N/m, free length l0/2, damping "
            f"2c = {2 * p.damping:g} N s/m, so the two in series are the paper's (K, l0, c) "
        ),
        ("spatial", "spring_b_left"): (
            f" side springs: K = {p.K:g} N/m, free length l0b, damping {p.damping:g} N s/m "
            "(paper s.3: dampers parallel to the springs) "
        ),
        ("joint", "bar_b1"): (
            " slide qpos = absolute bar length (ref = assembly length); damping is the paper's "
            f"{p.damping:g} N s/m in the prismatic joints "
        ),
    }


def _annotate(xml: str, comments: dict[tuple[str, str | None], str]) -> str:
    tree = etree.fromstring(xml.encode())
    for el in tree.iter():
        if not isinstance(el.tag, str):
            continue
        key = (el.tag, el.get("name") if el.tag != "default" else el.get("class"))
        text = comments.get(key) or comments.get((el.tag, None))
        if text and el.getparent() is not None:
            el.addprevious(etree.Comment(text))
    etree.indent(tree, space="  ")
    out = etree.tostring(tree, encoding="unicode") + "\n"
    header = (
        "<!-- Generated by tensegrity_sim.plant.mjcf from Params (Begey et al., ARK 2021, "
        "Table 1). Do not edit: run `tensegrity-sim model --out models`. -->\n"
    )
    return header + out


def robot_xml(
    params: Params | None = None,
    options: ModelOptions | None = None,
    mass: MassModel | None = None,
    load: Load | None = None,
) -> str:
    """The robot's MJCF as annotated XML text (what models/tensegrity.xml holds)."""
    p = params or Params()
    o = options or ModelOptions()
    mm = mass or MassModel()
    xml = build_robot(p, o, mass=mm, load=load).to_xml_string(precision=12, zero_threshold=1e-15)
    return _annotate(xml, _comments(p, o, mm))


def scene_xml(robot_file: str = ROBOT_FILE, rcm: tuple[float, float] = (0.0, 0.5)) -> str:
    """A scene around the robot: lights, floor, RCM marker and named cameras.

    Cameras: ``front`` frames the whole mechanism and the RCM, ``close`` the upper cross.

    Args:
        robot_file: The robot MJCF to include.
        rcm: O_RCM [m] in the paper's plane (Table 1: O_p = (0, 500) mm).
    """
    return f"""<!-- Generated by tensegrity_sim.plant.mjcf (tensegrity-sim model); do not edit. -->
<mujoco model="tensegrity scene">
  <include file="{robot_file}"/>
  <statistic center="0 0 0.3" extent="0.7"/>
  <visual>
    <rgba haze="0.15 0.25 0.35 1"/>
  </visual>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.95 0.96 0.98" rgb2="0.80 0.84 0.90"
      width="512" height="512"/>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.92 0.92 0.92"
      rgb2="0.85 0.85 0.85" markrgb="0.7 0.7 0.7" width="300" height="300"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.05"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.3 -1.0 1.2" dir="-0.2 0.8 -0.8" diffuse="0.7 0.7 0.7"/>
    <light name="fill" pos="-0.6 -0.8 0.8" dir="0.5 0.6 -0.4" diffuse="0.3 0.3 0.3"/>
    <geom name="floor" type="plane" size="1 1 0.01" pos="0 0.15 -0.03" material="grid"
      contype="0" conaffinity="0"/>
    <!-- the remote centre of motion O_RCM (Table 1: O_p = (0, 500) mm) -->
    <site name="rcm" pos="{rcm[0]:.12g} 0 {rcm[1]:.12g}" size="0.008" rgba="0.85 0.1 0.1 1"/>
    <camera name="front" pos="0 -1.55 0.27" xyaxes="1 0 0 0 0 1" fovy="35"/>
    <camera name="close" pos="0 -0.9 0.35" xyaxes="1 0 0 0 0 1" fovy="30"/>
  </worldbody>
</mujoco>
"""


def write_models(out_dir: str | Path, params: Params | None = None) -> list[Path]:
    """Write tensegrity.xml and scene.xml into out_dir (atomically); return their paths."""
    from tensegrity_sim.io.store import atomic_write_text

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = [
        (out / ROBOT_FILE, robot_xml(params)),
        (out / SCENE_FILE, scene_xml(ROBOT_FILE)),
    ]
    for path, text in files:
        atomic_write_text(path, text)
    return [f for f, _ in files]

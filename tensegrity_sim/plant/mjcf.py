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

``build_robot`` combines the parts: each sub-assembly has its builder in
``tensegrity_sim.plant.subassemblies``; the physics settings, the two loop closures, the
actuators and the comments on every tuned value are here.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from dm_control import mjcf  # the package __init__ has set MUJOCO_GL (dm_control probes GL)
from lxml import etree

from controllers.model import stack_statics
from controllers.model.inertia import MassModel
from controllers.model.loads import GRAVITY, Load
from controllers.model.params import Params
from controllers.model.stack import Robot, Stack, as_stack
from controllers.model.stack_names import stage_names
from tensegrity_sim.config.physics import PhysicsSettings
from tensegrity_sim.plant import subassemblies as parts
from tensegrity_sim.plant import tendons
from tensegrity_sim.plant.options import ModelOptions as ModelOptions

# The palette, re-exported for the renderer's colour keys (tensegrity_sim.render.encode).
from tensegrity_sim.plant.subassemblies import BLUE as BLUE
from tensegrity_sim.plant.subassemblies import CABLE as CABLE
from tensegrity_sim.plant.subassemblies import GREEN as GREEN
from tensegrity_sim.plant.subassemblies import GREEN_DARK as GREEN_DARK
from tensegrity_sim.plant.subassemblies import GREY as GREY
from tensegrity_sim.plant.subassemblies import NODE as NODE
from tensegrity_sim.plant.subassemblies import SPRING as SPRING

__all__ = [
    "ModelOptions",
    "build_robot",
    "reference_q",
    "robot_xml",
    "scene_xml",
    "write_models",
]

ROBOT_FILE = "tensegrity.xml"
SCENE_FILE = "scene.xml"


def reference_q(params: Robot) -> np.ndarray:
    """The configuration the model is assembled in [m], shape (2N,): the centre of the joint
    box (a stack: each stage's, or the nearest symmetric admissible one,
    ``stack_statics.reference_q``)."""
    if isinstance(params, Stack):
        return stack_statics.reference_q(params)
    return 0.5 * (np.asarray(params.q_min) + np.asarray(params.q_max))


def build_robot(
    params: Robot | None = None,
    options: ModelOptions | None = None,
    q_ref: np.ndarray | None = None,
    mass: MassModel | None = None,
    load: Load | None = None,
) -> mjcf.RootElement:
    """Build the robot's MJCF model: the physics settings, then each sub-assembly bottom-up
    (``tensegrity_sim.plant.subassemblies``), then the loop closures and the actuators.

    Args:
        params: The robot: the paper's ``Params`` (Table 1 by default) or a ``Stack``.
        options: Numerical settings.
        q_ref: Assembly configuration [m], shape (2N,); ``reference_q`` by default.
        mass: Mass figures beyond Table 1 (``MassModel()`` by default); every body's
            <inertial> comes from ``controllers.model.inertia.mass_distribution`` (a payload too).
        load: Gravity and tool loads (``controllers.model.loads``); None: none, and gravity as
            ``options.gravity`` says (-9.81 m/s^2 along the paper's -y). A load's gravity
            replaces options.gravity; its constant force and torque act on the ``payload``
            body at O_m (``Plant`` writes them to xfrc_applied); its tissue is a zero-length
            spring tendon from a slider on the tool axis to the anchor.

    Returns:
        The dm_control.mjcf root element of the robot.

    Raises:
        ValueError: if q_ref is not admissible.
    """
    p = params or Params()
    o = options or ModelOptions()
    mm = mass or MassModel()
    q_ref = reference_q(p) if q_ref is None else np.asarray(q_ref, dtype=float)
    asm = parts.assembly(p, mm, q_ref)
    ld = load or Load()
    root = mjcf.RootElement(model="tensegrity")
    _physics(root, o, load)
    parts.add_defaults(root, mm)
    below = parts.add_base(root, asm)
    for k in range(asm.stack.n_stages):  # bottom-up: a cross, then the part above it
        carrier, angle = parts.add_bar_cable_cross(asm, k, below)
        below = parts.add_component(asm, k, carrier, angle)
    parts.add_payload(asm, below, ld)
    tendons.add_springs(root, asm)
    tendons.add_tissue(root, asm, below, ld)
    tendons.add_cables(root, asm)
    _closures(root, asm, o)
    _actuators(root, asm, o)
    return root


def _physics(root: mjcf.RootElement, o: ModelOptions, load: Load | None) -> None:
    """Compiler, integrator, gravity, contacts and the offscreen buffer's size."""
    root.compiler.angle = "radian"
    root.compiler.autolimits = True
    root.option.timestep = o.timestep
    root.option.integrator = _MJCF_NAMES.get(o.integrator, o.integrator)
    for key in ("solver", "iterations", "tolerance", "jacobian"):  # MuJoCo's unless set
        value = getattr(o, key)
        if value != PhysicsSettings.default(key):
            setattr(root.option, key, _MJCF_NAMES.get(value, value))
    if load is not None:
        root.option.gravity = [load.gravity[0], 0, load.gravity[1]]
    else:
        root.option.gravity = [0, 0, -GRAVITY] if o.gravity else [0, 0, 0]
    root.option.flag.contact = "disable"
    root.visual.__getattr__("global").offwidth = 1920
    root.visual.__getattr__("global").offheight = 1080
    root.visual.headlight.ambient = [0.35, 0.35, 0.35]


# MJCF's spelling of the physics settings' names where it differs
_MJCF_NAMES = {"euler": "Euler", "rk4": "RK4", "newton": "Newton", "cg": "CG", "pgs": "PGS"}


def _closures(root: mjcf.RootElement, asm: parts.Assembly, o: ModelOptions) -> None:
    """One ``connect`` per cross: bar 2's tip onto node A_top (the paper: b2's onto A2, bar
    B3-A4's onto A4)."""
    solref = [o.closure_solref, 1.0]
    solimp = [0.999, 0.9999, 0.001, 0.5, 2]
    for nm in asm.names:
        root.equality.add(
            "connect",
            name=f"close_{nm.a_top}",
            site1=asm.sites[nm.a_tip],
            site2=asm.sites[nm.a_top],
            solref=solref,
            solimp=solimp,
        )


def _actuators(root: mjcf.RootElement, asm: parts.Assembly, o: ModelOptions) -> None:
    """Position servos on the bars' slides and, pulling only, on the cables' lengths, stage
    by stage (the paper: b1, b2, c1, c2; ``ramp``: the set-point is the activation,
    integrating the rate in ctrl; force kp (act - length) - kv rate, the same as a position
    servo's with act as its ctrl)."""
    bar_force = [-o.bar_force_max, o.bar_force_max] if o.bar_force_max else None
    cable_force = [-o.cable_force_max, 0.0]
    for st, nm in zip(asm.stack.stages, asm.names, strict=True):
        # drives a joint or a tendon, kp, kv, forcerange or None
        drives, kp, kv, forcerange = (("tendon", o.kp_cable, o.kv_cable, cable_force)
                                      if st.is_cables else
                                      ("joint", o.kp_bar, o.kv_bar, bar_force))  # fmt: skip
        for name, target in zip(nm.actuators, nm.drives, strict=True):
            if o.drive == "ramp":
                act = root.actuator.add(
                    "general", name=f"act_{name}", dyntype="integrator", gainprm=[kp],
                    biastype="affine", biasprm=[0.0, -kp, -kv], actlimited=True,
                    actrange=[st.rho_min, st.rho_max], **{drives: target},
                )  # fmt: skip
                if forcerange is not None:
                    act.forcerange = forcerange
                continue
            act = root.actuator.add(
                "position", name=f"act_{name}", kp=kp, ctrlrange=[st.rho_min, st.rho_max],
                **{drives: target},
            )  # fmt: skip
            if kv:
                act.kv = kv
            if forcerange is not None:
                act.forcerange = forcerange


# Why each tuned value is what it is; written into the XML next to the element it concerns.
def _comments(robot: Robot, o: ModelOptions, mm: MassModel) -> dict[tuple[str, str | None], str]:
    dt = o.timestep
    stack, names = as_stack(robot), stage_names(robot)
    acts = [(st, nm) for st, nm in zip(stack.stages, names, strict=True)]
    bars = [nm.actuators[0] for st, nm in acts if not st.is_cables]
    cables = [nm.actuators[0] for st, nm in acts if st.is_cables]
    out = {
        ("option", None): (
            f" timestep {dt:g} s: kp and the tendon springs/dampers between light nodes are "
            "integrated explicitly; 1 ms oscillated for ever in some configurations, 0.5 ms "
            "settles (measured by settling the plant). implicitfast: joint damping implicit. "
        ),
        ("flag", None): " contacts off: the bars of a Snelson cross cross each other ",
        ("connect", f"close_{names[0].a_top}"): (
            f" solref ({2 * dt:g}, 1) = (2 timestep, critical) and solimp 0.999..0.9999: with "
            "the defaults the loop closures sag by centimetres under ~30 N spring loads "
        ),
        ("default", "node_body"): (
            f" node bodies: {mm.node_mass:g} kg each (small, stated; the paper's nodes are "
            "massless) sliding on rails: removes the zero-stiffness rigid rotations "
        ),
        ("body", f"node_{names[0].a_bot}"): (
            " every body's <inertial> is controllers.model.inertia.mass_distribution (geoms are "
            "massless visuals); the analytic dynamics model reads the same table "
        ),
    }
    if bars:
        out[("position", f"act_{bars[0]}")] = (
            f" kp {o.kp_bar:g} N/m: bar compression is at most ~60 N, i.e. < 0.6 mm servo "
            "compliance; the controllers feed back measured lengths, not commands. "
            f"kv {o.kv_bar:g} N s/m (about critical for the 0.125 kg rod) and a "
            f"{o.bar_force_max:g} N force limit (4x the static loads): without them a 10 mm "
            "set-point step threw the cable cross onto its mirror branch "
        )
    if cables:
        out[("position", f"act_{cables[0]}")] = (
            f" kp {o.kp_cable:g} N/m: stiff length servo; forcerange [-{o.cable_force_max:g}, 0] "
            "N makes the cable pull only (a slack cable exerts no force) and bounds the pull "
            f"of a set-point step; kv {o.kv_cable:g} N s/m damps the servo while it pulls "
        )
    # the paper's robot: its one K and damping, said once; a stack: each stage's own
    for st, nm in acts if isinstance(robot, Stack) else acts[:1]:
        out[("spatial", f"{nm.springs}_bottom_left")] = (
            f" half springs: stiffness 2K = {2 * st.K:g} N/m, free length l0/2, damping "
            f"2c = {2 * st.damping:g} N s/m, so the two in series are the paper's (K, l0, c) "
        )
        if st.is_cables:
            continue
        free = "l0" if isinstance(robot, Stack) else "l0b"
        out[("spatial", f"{nm.springs}_left")] = (
            f" side springs: K = {st.K:g} N/m, free length {free}, damping {st.damping:g} N s/m "
            "(paper s.3: dampers parallel to the springs) "
        )
        out[("joint", nm.drives[0])] = (
            " slide qpos = absolute bar length (ref = assembly length); damping is the paper's "
            f"{st.damping:g} N s/m in the prismatic joints "
        )
    return out


def _annotate(xml: str, comments: dict[tuple[str, str | None], str], robot: Robot) -> str:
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
    if isinstance(robot, Stack):
        header = (f"<!-- Generated by tensegrity_sim.plant.mjcf from a robot file's stack "
                  f"({robot.label()}). Do not edit: run `tensegrity-sim model --params "
                  "ROBOT.toml --out DIR`. -->\n")  # fmt: skip
    else:
        header = (
            "<!-- Generated by tensegrity_sim.plant.mjcf from Params (Begey et al., ARK 2021, "
            "Table 1). Do not edit: run `tensegrity-sim model --out models`. -->\n"
        )
    return header + out


def robot_xml(
    params: Robot | None = None,
    options: ModelOptions | None = None,
    mass: MassModel | None = None,
    load: Load | None = None,
) -> str:
    """The robot's MJCF as annotated XML text (what models/tensegrity.xml holds).

    Kept per process for the last few inputs (all frozen values): a sweep's points build the
    same model, which costs 0.08 s.
    """
    return _robot_xml(params or Params(), options or ModelOptions(), mass or MassModel(), load)


@functools.lru_cache(maxsize=16)
def _robot_xml(p: Params, o: ModelOptions, mm: MassModel, load: Load | None) -> str:
    xml = build_robot(p, o, mass=mm, load=load).to_xml_string(precision=12, zero_threshold=1e-15)
    return _annotate(xml, _comments(p, o, mm), p)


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


def write_models(out_dir: str | Path, params: Robot | None = None) -> list[Path]:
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

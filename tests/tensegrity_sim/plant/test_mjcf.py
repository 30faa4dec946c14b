"""The generated MJCF: committed files, names, annotations, loading."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from controllers.model.inertia import MassModel
from tensegrity_sim import Params
from tensegrity_sim.plant.mjcf import (
    ModelOptions,
    build_robot,
    reference_q,
    robot_xml,
    scene_xml,
    write_models,
)

MODELS = Path(__file__).resolve().parents[3] / "models"


def _canonical(xml: str) -> tuple:
    """An MJCF text as (tag, attributes, text, children), comments kept, numbers as floats:
    what the model is, not how dm_control's writer orders attributes, sections or prints
    numbers."""
    import xml.etree.ElementTree as ET

    def value(v: str) -> tuple:
        def token(t: str) -> float | str:
            try:
                return float(t)
            except ValueError:
                return t

        return tuple(token(t) for t in v.split())

    def walk(e: ET.Element) -> tuple:
        attrs = tuple(sorted((k, value(v)) for k, v in e.attrib.items()))
        text = " ".join((e.text or "").split())
        tag = "#comment" if e.tag is ET.Comment else str(e.tag)
        return (tag, attrs, text, tuple(walk(c) for c in e))

    head, root, body = xml.partition("<mujoco")  # our header comment holds "--": as text
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    tag, attrs, text, sections = walk(ET.fromstring(root + body, parser=parser))
    # MJCF's top-level sections may come in any order (dm_control's writer changed it);
    # within a section, and between sections of one kind, order is the model's.
    return head.strip(), (tag, attrs, text, tuple(sorted(sections, key=lambda c: c[0])))


def test_committed_models_equal_generator_output(tmp_path):
    """models/ holds what `tensegrity-sim model` writes from the defaults: the same elements,
    attributes, values and comments (attribute order and number spelling are dm_control's)."""
    written = write_models(tmp_path)
    for f in written:
        committed = MODELS / f.name
        assert committed.exists(), f"{committed} missing: run `tensegrity-sim model --out models`"
        assert _canonical(committed.read_text()) == _canonical(f.read_text()), (
            f"{committed} differs from the generator: run `tensegrity-sim model --out models`"
        )


def test_model_has_meaningful_names():
    """Bars, cables, springs, actuators and closures carry the indexed names users rely on."""
    m = mujoco.MjModel.from_xml_string(robot_xml())
    for j in ("bar_b1", "bar_b2", "rail_a1", "hinge_mid", "hinge_platform"):
        assert m.joint(j).id >= 0
    tendons = {m.tendon(i).name for i in range(m.ntendon)}
    assert {"cable_c1", "cable_c2", "spring_b_left", "spring_b_right"} <= tendons
    for cross in ("b_bottom", "b_top", "c_bottom", "c_top"):
        assert {f"spring_{cross}_left", f"spring_{cross}_right"} <= tendons
    assert [m.actuator(i).name for i in range(m.nu)] == ["act_b1", "act_b2", "act_c1", "act_c2"]
    assert m.neq == 2 and m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def test_model_physics_follow_params():
    """Masses, stiffnesses, free lengths and dampers are Table 1's (halves: 2K, l0/2, 2c)."""
    p = Params()
    m = mujoco.MjModel.from_xml_string(robot_xml(p))
    o = MassModel()  # the node mass moved from ModelOptions to the mass model
    bars = [m.body(f"bar_b{i}_sleeve").mass[0] + m.body(f"bar_b{i}_rod").mass[0] for i in (1, 2)]
    assert bars == pytest.approx([p.mb, p.mb])
    assert m.body("bar_c1").mass[0] == pytest.approx(p.mb)
    assert m.body("intermediate").mass[0] == pytest.approx(p.mp)
    assert m.body("platform").mass[0] == pytest.approx(p.mp)
    nodes = [m.body(f"node_{n}").mass[0] for n in ("a1", "b1", "a2", "a3", "b3", "a4")]
    assert nodes == pytest.approx([o.node_mass] * 6)
    assert float(m.body_mass.sum()) == pytest.approx(4 * p.mb + 2 * p.mp + 6 * o.node_mass)

    def spring(name):
        i = m.tendon(name).id
        return m.tendon_stiffness[i], m.tendon_lengthspring[i, 0], m.tendon_damping[i]

    assert spring("spring_b_bottom_left") == pytest.approx((2 * p.K, p.l0b / 2, 2 * p.damping))
    assert spring("spring_b_left") == pytest.approx((p.K, p.l0b, p.damping))
    assert spring("spring_c_top_right") == pytest.approx((2 * p.K, p.l0c / 2, 2 * p.damping))
    for poly in ("tendon_stiffnesspoly", "tendon_dampingpoly"):  # linear springs (an older
        assert not getattr(m, poly, np.zeros(1)).any()  # MuJoCo has no other kind)
    assert m.joint("bar_b1").damping[0] == pytest.approx(p.damping)
    assert spring("cable_c1")[0] == 0.0
    assert m.actuator("act_c1").forcerange[1] == 0.0  # a cable only pulls
    assert m.opt.gravity.tolist() == [0, 0, 0]


def test_gravity_option():
    """gravity=True adds -9.81 m/s^2 along the paper's -y (MuJoCo -z)."""
    m = mujoco.MjModel.from_xml_string(robot_xml(options=ModelOptions(gravity=True)))
    assert m.opt.gravity.tolist() == [0, 0, -9.81]


def test_every_tuned_value_is_commented():
    """The XML explains the time step, solref/solimp, kp, node mass and spring split."""
    xml = robot_xml()
    for needle in ("timestep", "solref", "kp", "node bodies", "half springs", "contacts off"):
        assert f"<!-- {needle}" in xml or needle in xml.split("-->")[0] or f" {needle}" in xml
    assert xml.count("<!--") >= 9


def test_scene_loads_and_steps_without_warnings(tmp_path):
    """scene.xml (with the robot included) compiles, has the cameras and steps cleanly."""
    write_models(tmp_path)
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml"))
    assert m.camera("front").id >= 0 and m.site("rcm").id >= 0
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, 200)
    assert all(d.warning[i].number == 0 for i in range(len(d.warning)))
    assert "include" in scene_xml()


@pytest.mark.parametrize(
    "changes",
    [{}, {"K": 400.0, "l0b": 0.12, "l0c": 0.09, "delta_ec": 0.11}, {"L": 0.25, "l0c": 0.15}],
)
def test_generator_accepts_other_params(changes):
    """Any valid Params compiles, assembled so that the connect sites coincide."""
    p = Params().replace(**changes)
    m = mujoco.MjModel.from_xml_string(robot_xml(p))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for a, b in (("a2", "a2_tip"), ("a4", "a4_tip")):
        assert np.linalg.norm(d.site(a).xpos - d.site(b).xpos) < 1e-9


def test_each_subassembly_builder_adds_its_own_bodies_and_sites():
    """The builders compose bottom-up; each adds the bodies and sites of its part only."""
    from dm_control import mjcf as dm_mjcf

    from tensegrity_sim.plant import subassemblies as parts
    from tensegrity_sim.plant import tendons

    p = Params()
    asm = parts.assembly(p, MassModel(), reference_q(p))
    root = dm_mjcf.RootElement(model="parts")
    parts.add_defaults(root, MassModel())

    def bodies():
        return {b.name for b in root.worldbody.find_all("body")}

    base = parts.add_base(root, asm)
    assert bodies() == set() and set(asm.sites) == {"o0"}
    rod1, th1 = parts.add_bar_cross(asm, 0, base)
    assert bodies() == {"node_a1", "node_b1", "bar_b1_sleeve", "bar_b1_rod", "bar_b2_sleeve",
                        "bar_b2_rod"}  # fmt: skip
    assert set(asm.sites) == {"o0", "a1", "b1", "b2", "a2_tip"}
    before = bodies()
    mid = parts.add_intermediate(asm, 0, rod1, th1)
    assert bodies() - before == {"intermediate", "node_a2"}
    before = bodies()
    bar_c1, g1 = parts.add_cable_cross(asm, 1, mid)
    assert bodies() - before == {"node_a3", "node_b3", "bar_c1", "bar_c2"}
    before = bodies()
    parts.add_platform(asm, bar_c1, g1)
    assert bodies() - before == {"platform", "node_a4"}
    tendons.add_springs(root, asm)
    tendons.add_cables(root, asm)
    assert len(root.tendon.spatial) == 12  # 8 half springs, 2 side springs, 2 cables


def test_an_inadmissible_assembly_configuration_is_refused():
    """The crosses cannot be assembled where they do not close."""
    with pytest.raises(ValueError, match="not admissible"):
        build_robot(q_ref=np.array([0.3, 0.3, 0.3, 0.3]))

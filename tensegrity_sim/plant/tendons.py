"""The robot's tendons as MJCF: the springs, the cables and the tissue of a load.

Spatial tendons between the sites the sub-assemblies (``tensegrity_sim.plant.subassemblies``)
have named: each cross's bottom and top sides as the paper's two halves (2K, l0/2, 2c) meeting
at the rail centres, a bar cross's left and right sides (K, l0, c), a cable cross's cables
(driven by the actuators of ``tensegrity_sim.plant.mjcf``) and, with a load, the tissue.
"""

from __future__ import annotations

from dm_control import mjcf

from controllers.model.loads import Load
from tensegrity_sim.plant.subassemblies import GREY, Assembly

__all__ = ["TISSUE_SLIDER_MASS", "add_cables", "add_springs", "add_tissue"]

TISSUE_SLIDER_MASS = 0.01  # [kg]: light against the platform, slow enough for the 0.5 ms step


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
    """The springs as spatial tendons, stage by stage: each cross's bottom and top side as two
    halves (2K, l0/2, 2c) meeting at the rail centre; then each bar cross's left and right
    sides (K, l0, c), with the stage's own K, l0 and c."""
    for st, nm in zip(asm.stack.stages, asm.names, strict=True):
        K, c, l0 = st.K, st.damping, st.l0
        for side, (left, centre, right) in (("bottom", (nm.a_bot, nm.o_bot, nm.b_bot)),
                                            ("top", (nm.a_top, nm.o_top, nm.b_top))):  # fmt: skip
            name = f"{nm.springs}_{side}"
            _tendon(root, asm, f"{name}_left", (left, centre), 2 * K, l0 / 2, 2 * c, "spring")
            _tendon(root, asm, f"{name}_right", (centre, right), 2 * K, l0 / 2, 2 * c, "spring")
    for st, nm in zip(asm.stack.stages, asm.names, strict=True):
        if not st.is_cables:
            K, c, l0 = st.K, st.damping, st.l0
            _tendon(root, asm, f"{nm.springs}_left", (nm.a_bot, nm.a_top), K, l0, c, "spring")
            _tendon(root, asm, f"{nm.springs}_right", (nm.b_bot, nm.b_top), K, l0, c, "spring")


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
    """The actuated cables of every cable cross, cable 1 (A_bot-A_top) and cable 2
    (B_bot-B_top), as spatial tendons."""
    for st, nm in zip(asm.stack.stages, asm.names, strict=True):
        if st.is_cables:
            for name, ends in zip(nm.drives, ((nm.a_bot, nm.a_top), (nm.b_bot, nm.b_top)),
                                  strict=True):  # fmt: skip
                t = root.tendon.add("spatial", name=name, dclass="cable")
                for e in ends:
                    t.add("site", site=asm.sites[e])

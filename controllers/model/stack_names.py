"""The names of a robot's parts: MJCF bodies, joints, sites, tendons and actuators per stage.

The model side (the mass table, the small-motion model) and the plant (the MJCF generator, its
readings) pair bodies, tendons and actuators by these names. The paper's robot keeps the names
it always had (``node_a1``, ``bar_b1``, ``act_c2``, ``spring_b_left``, ``intermediate``, ...),
so ``models/`` and its run folders' columns (``rho_b1``, ``tension_c1``) stay as they were;
every other stack gets indexed names, stage k = 1..N bottom-up (``node_stage2_a1``,
``stage3_cable_2``, ``act_stage1_bar_1``, ``spring_stage2_bottom_left``, ``intermediate_1``
between stages 1 and 2, ``platform`` on top). Numpy only.
"""

from __future__ import annotations

from typing import NamedTuple

from controllers.model.stack import Robot, Stack

__all__ = ["StageNames", "spring_tendon_names", "stage_names"]


class StageNames(NamedTuple):
    """The names of one stage's parts and of the component above it.

    Attributes:
        a_bot, b_bot, a_top: Node sites (their bodies ``node_<name>``, joints ``rail_<name>``).
        b_top: The site at bar 1's tip (B_top; the component above hangs there).
        a_tip: The site at bar 2's tip, closed onto node ``a_top``.
        actuators: The two actuators' names (log columns ``rho_<name>``, ``act_<name>``).
        bars: The two bars' bodies (bars: ``<name>_sleeve`` and ``<name>_rod``).
        hinges: The two bars' hinge joints at their bottom nodes.
        drives: What the actuators drive: the bars' slide joints, or the cables' tendons.
        springs: Prefix of the stage's spring tendons (``<prefix>_bottom_left``, ...).
        component: The body above the stage (an intermediate component or the platform).
        component_hinge: Its hinge at B_top.
        o_bot: The site where the bottom half springs meet (the rail centre below).
        o_top: The site where the top half springs meet (the component's lower rail centre).
        box: The component's box geom; rail_lower, rail_upper: its rails' geoms (no upper rail
            on the platform: "").
    """

    a_bot: str
    b_bot: str
    a_top: str
    b_top: str
    a_tip: str
    actuators: tuple[str, str]
    bars: tuple[str, str]
    hinges: tuple[str, str]
    drives: tuple[str, str]
    springs: str
    component: str
    component_hinge: str
    o_bot: str
    o_top: str
    box: str
    rail_lower: str
    rail_upper: str


_PAPER = (
    StageNames("a1", "b1", "a2", "b2", "a2_tip", ("b1", "b2"), ("bar_b1", "bar_b2"),
               ("hinge_b1", "hinge_b2"), ("bar_b1", "bar_b2"), "spring_b", "intermediate",
               "hinge_mid", "o0", "ob", "intermediate", "rail_mid_lower", "rail_mid_upper"),
    StageNames("a3", "b3", "a4", "b4", "a4_tip", ("c1", "c2"), ("bar_c1", "bar_c2"),
               ("hinge_bar_c1", "hinge_bar_c2"), ("cable_c1", "cable_c2"), "spring_c",
               "platform", "hinge_platform", "oc", "om", "platform", "rail_platform", ""),
)  # fmt: skip


def _indexed(stack: Stack) -> tuple[StageNames, ...]:
    out = []
    n = stack.n_stages
    for k in range(1, n + 1):
        st = f"stage{k}"
        top = k == n
        comp = "platform" if top else f"intermediate_{k}"
        acts = stack.actuator_names[2 * k - 2 : 2 * k]
        bars = (f"{st}_bar_1", f"{st}_bar_2")
        out.append(StageNames(
            f"{st}_a1", f"{st}_b1", f"{st}_a2", f"{st}_b2", f"{st}_a2_tip", acts, bars,
            tuple(f"hinge_{b}" for b in bars), acts, f"spring_{st}", comp, f"hinge_{comp}",
            "o0" if k == 1 else f"o_{st}_bottom", "om" if top else f"o_{st}_top", comp,
            "rail_platform" if top else f"rail_{comp}_lower", "" if top else f"rail_{comp}_upper",
        ))  # fmt: skip
    return tuple(out)


def stage_names(robot: Robot) -> tuple[StageNames, ...]:
    """Every stage's names, bottom-up: the paper's for ``Params``, indexed for a ``Stack``.

    For the indexed names the upper rail centre of the component above stage k is
    ``o_stage<k+1>_bottom``, where stage k + 1's bottom half springs meet.
    """
    if isinstance(robot, Stack):
        return _indexed(robot)
    return _PAPER  # the paper's robot: two stages, bars under cables


def spring_tendon_names(robot: Robot) -> tuple[str, ...]:
    """The spring tendons' names in the order of ``stack_coordinates.tendon_table``: every
    stage's four half springs (``<prefix>_bottom_left``, ``_bottom_right``, ``_top_left``,
    ``_top_right``), then the bar stages' side springs (``<prefix>_left``, ``_right``); for
    the paper's robot ``coordinates.TENDONS``' names."""
    names = stage_names(robot)
    halves = tuple(f"{nm.springs}_{side}_{end}" for nm in names
                   for side in ("bottom", "top") for end in ("left", "right"))  # fmt: skip
    bars = [nm for nm, cables in zip(names, _cable_stages(robot), strict=True) if not cables]
    return halves + tuple(f"{nm.springs}_{end}" for nm in bars for end in ("left", "right"))


def _cable_stages(robot: Robot) -> tuple[bool, ...]:
    """Per stage whether it is cable-actuated (the paper's: bars, then cables)."""
    if isinstance(robot, Stack):
        return tuple(s.is_cables for s in robot.stages)
    return (False, True)

"""The mass distribution of any stack: which body carries which mass, stage by stage.

The same figures as the paper's (``controllers.model.inertia``), cross by cross: three small
node bodies per stage (A_bot, B_bot on the rail below, A_top on the rail above; B_top is bar 1's
tip); a bar stage's telescopes (sleeve and rod, each half of its bar mass, ``MassModel``'s
ratios of its ``rho_min``); a cable stage's fixed bars (uniform capsules of its bar mass and
length L); each intermediate component a uniform box of its mass, as wide as the wider of the
stages it joins (``Stack.component_half_width``) and 2 lp thick; the platform a box of the top
stage's rail width. The MJCF generator writes every body's ``<inertial>`` from this table and
the small-motion model (``controllers.model.stack_dynamics``) reads it, by the names of
``controllers.model.stack_names``. For the paper's robot it is ``inertia.mass_distribution``,
value for value and in the same order. Numpy only.
"""

from __future__ import annotations

from controllers.model.inertia import BodyMass, MassModel, _box, _capsule, mass_distribution
from controllers.model.stack import Robot, Stack
from controllers.model.stack_names import stage_names

__all__ = ["stack_mass_distribution"]


def _stack_bodies(stack: Stack, m: MassModel) -> dict[str, BodyMass]:
    names = stage_names(stack)
    out: dict[str, BodyMass] = {}
    sphere = 0.4 * m.node_mass * m.node_radius**2
    for nm in names:
        for n in (nm.a_bot, nm.b_bot, nm.a_top):
            out[f"node_{n}"] = BodyMass(f"node_{n}", m.node_mass, (0.0, 0.0), (sphere,) * 3)
    last = stack.n_stages - 1
    for k, (st, nm) in enumerate(zip(stack.stages, names, strict=True)):
        if st.is_cables:
            for b in nm.bars:
                out[b] = BodyMass(b, st.bar_mass, (st.L / 2, 0.0),
                                  _capsule(st.bar_mass, m.fixed_bar_radius, st.L))  # fmt: skip
        else:
            ell = m.telescope_ratio * st.rho_min
            m_sleeve = m.sleeve_share * st.bar_mass
            m_rod = st.bar_mass - m_sleeve
            for b in nm.bars:
                out[f"{b}_sleeve"] = BodyMass(f"{b}_sleeve", m_sleeve, (ell / 2, 0.0),
                                              _capsule(m_sleeve, m.sleeve_radius, ell))  # fmt: skip
                out[f"{b}_rod"] = BodyMass(f"{b}_rod", m_rod, (-ell / 2, 0.0),
                                           _capsule(m_rod, m.rod_radius, ell))  # fmt: skip
        hx = stack.component_half_width(k)
        if k < last:
            c = stack.intermediates[k]
            box = _box(c.mass, hx, m.box_half_depth, c.lp)
            out[nm.component] = BodyMass(nm.component, c.mass, (0.0, c.lp), box)
        else:
            p = stack.platform
            box = _box(p.mass, hx, m.box_half_depth, p.half_thickness)
            out[nm.component] = BodyMass(nm.component, p.mass, (0.0, p.half_thickness), box)
    if m.payload > 0:
        moment = 0.4 * m.payload * m.payload_radius**2
        out["payload"] = BodyMass("payload", m.payload, (0.0, 0.0), (moment,) * 3)
    return out


def stack_mass_distribution(robot: Robot, model: MassModel | None = None) -> dict[str, BodyMass]:
    """Every body's mass, centre of mass and inertia, by MJCF body name.

    Args:
        robot: The paper's ``Params`` (``inertia.mass_distribution``) or a ``Stack``.
        model: Figures beyond the robot's own (``MassModel()`` by default; its platform
            thickness is the stack's ``Platform.half_thickness`` for a stack).

    Returns:
        Body name -> BodyMass, nodes first, then stage by stage its bars and the component
        above it (a ``payload`` body fixed to the platform when ``model.payload > 0``).
    """
    m = model or MassModel()
    if isinstance(robot, Stack):
        return _stack_bodies(robot, m)
    return mass_distribution(robot, m)

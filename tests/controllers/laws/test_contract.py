"""The contract of every registered law and cost, checked the same way for each (as
dm_control's suite_test.py runs every task through the same checks).

The tests are parametrized over the registry at collection time (the built-in laws and costs,
and the shipped plug-in ``gravity_aware``): a new law or cost is covered without editing this
file, except for what only its author can say: a law states its invariant in ``INVARIANTS``
(a missing one fails), and a constructor input that is not a scenario key needs an example in
``example_inputs``.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import tomllib
from typing import Any

import numpy as np
import pytest

from controllers.laws import gravity_aware, registry
from controllers.laws.settings import Settings
from controllers.model import kinematics, tomlio
from controllers.model.equilibrium import equilibrium_loaded
from controllers.model.loads import Load
from controllers.model.params import Params

SEED = 17_2021  # every random draw in this module derives from this
P = Params()
LAWS = tuple(sorted({*registry.law_names(), "gravity_aware"}))  # the shipped plug-in too
COSTS = registry.cost_names()


@pytest.fixture(autouse=True, scope="module")
def _plugin_law():
    """gravity_aware registered for this module (as its scenarios' plugins key does), and
    removed afterwards if it was not registered before."""
    was = "gravity_aware" in registry.law_names()
    gravity_aware.register()
    yield
    if not was:
        registry.unregister_law("gravity_aware")


# --- what only a law's author can say -----------------------------------------------------


def _jacobian_rate(ctl, q, x, xr, xdr, qd):
    """J(q) qdot and the task rate v = P (x - x*) (+ xdot*) (Eqs. 13-14, the plan's pull)."""
    return kinematics.jacobian(q, P) @ qd, np.array(ctl.task_velocity(x, xr, xdr))


def _scaled_rate(ctl, q, x, xr, xdr, qd):
    """J(q) qdot and lambda v: SNS keeps the task's direction, scaled by ``last_scale``."""
    lhs, v = _jacobian_rate(ctl, q, x, xr, xdr, qd)
    return lhs, ctl.last_scale * v


def _dynamic_rate(ctl, q, x, xr, xdr, qd):
    """J_d qdot and xdot* + P (forward(q) - x*): the shape-lag law on its first tick (the
    free coordinates at rest, so the model's pose is forward(q) = x)."""
    Jd = ctl.dynamic_jacobian(kinematics.jacobian(q, P))
    return Jd @ qd, np.array(ctl.task_velocity(x, xr, xdr))


def _loaded_rate(ctl, q, x, xr, xdr, qd):
    """J_loaded qdot and P (forward_loaded(q) - x*) (+ xdot*): Eq. 14 on the loaded model."""
    pose = equilibrium_loaded(np.asarray(q), P, Load()).pose
    J = np.reshape(ctl.jacobian_flat(q.tolist()), (3, 4))
    return J @ qd, np.array(ctl.task_velocity(pose.tolist(), xr, xdr))


INVARIANTS = {
    "pinv": _jacobian_rate,
    "gradient_projection": _jacobian_rate,
    "global_plan": _jacobian_rate,
    "sns": _scaled_rate,
    "shape_lag": _dynamic_rate,
    "gravity_aware": _loaded_rate,
    "tension_qp": _jacobian_rate,  # the task is an equality while it is feasible
}
"""Each law's stated invariant: (lhs, rhs) that must be equal when no limit is active."""


def example_inputs(controller: type, q0: np.ndarray) -> dict[str, Any]:
    """Example values of the constructor's required inputs (arguments that are not scenario
    keys): a plan of three samples about q0 for ``plan_t``/``plan_q``."""
    examples = {
        "plan_t": [0.0, 0.5, 1.0],
        "plan_q": q0 + np.outer([0.0, 1.0, 2.0], [1e-3, -1e-3, 0.0, 0.0]),
    }
    skip = ("self", "params", "settings")
    params = inspect.signature(controller.__init__).parameters.values()
    required = [p.name for p in params if p.default is p.empty and p.name not in skip]
    unknown = [n for n in required if n not in examples]
    if unknown:
        pytest.fail(f"{controller.__name__}: give example_inputs an example of {unknown}")
    return {n: examples[n] for n in required}


# --- helpers ----------------------------------------------------------------------------


def states(n: int, seed: int):
    """n seeded states (q, x = forward(q), x*, xdot*) inside the joint box (10 mm from every
    limit), a reference a few mm / deg away moving at a few mm/s."""
    rng = np.random.default_rng(seed)
    for q in kinematics.sample_admissible(P, n, rng, margin=0.01):
        x = kinematics.forward(q, P)
        xr = x + rng.normal(0.0, [1e-3, 1e-3, 0.01])
        xdr = rng.normal(0.0, [2e-3, 2e-3, 0.01])
        yield q, x, xr, xdr


def build(name: str, q0: np.ndarray, settings: Any = None):
    """The law by name, from its settings (None: its defaults) and example inputs."""
    entry = registry.law_entry(name)
    return registry.make_controller(name, P, settings, **example_inputs(entry.controller, q0))


def random_table(cls: type[Settings], rng: np.random.Generator) -> dict[str, Any]:
    """A random admissible table of a settings class's keys (custom keys keep their default;
    a chosen cost's keys are drawn too)."""
    table = {}
    for name, spec in cls.specs().items():
        lo, hi = max(spec.lo, -1e3), min(spec.hi, spec.lo + 10.0 if spec.lo > -math.inf else 1e3)
        value: Any
        if spec.kind == "number":
            value = float(rng.uniform(lo, hi)) if hi > lo else lo
        elif spec.kind == "integer":
            value = int(rng.integers(int(lo), int(min(hi, lo + 1000)) + 1))
        elif spec.kind == "boolean":
            value = bool(rng.integers(2))
        elif spec.kind == "string":
            value = f"s{rng.integers(100)}"
        elif spec.kind == "choice":
            value = str(rng.choice(spec.names()))
        elif spec.kind == "vector":
            value = [float(v) for v in rng.uniform(lo, hi, spec.n)]
        else:
            continue
        table[name] = value
    extra = set(cls.keys(table)) - set(cls.specs())
    if extra:  # the chosen cost's keys (WithCost)
        cost = registry.cost_entry(table["cost"]).settings
        table |= {k: v for k, v in random_table(cost, rng).items() if k in extra}
    return table


def toml_round_trip(settings: Settings, law: str) -> Settings:
    """The settings written as a scenario's [controller] TOML and read back."""
    text = tomlio.dumps({"controller": {"law": law, **settings.to_dict()}})
    table = tomllib.loads(text)["controller"]
    assert table.pop("law") == law
    return type(settings).from_mapping(table, "round-trip.toml")


# --- laws ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", LAWS)
def test_law_builds_from_its_defaults(name):
    """Every law builds from its settings' defaults, keeps them frozen, and is registered
    under its name with its settings class."""
    entry = registry.law_entry(name)
    q0 = next(states(1, SEED))[0]
    ctl = build(name, q0)
    assert type(ctl) is entry.controller and ctl.name == name
    assert type(ctl.settings) is entry.settings and ctl.settings == entry.settings()
    assert entry.controller.settings_class is entry.settings and entry.settings.law == name
    key = next(iter(entry.settings.specs()), "law")
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(ctl.settings, key, entry.settings.default(key) if key != "law" else name)


@pytest.mark.parametrize("name", LAWS)
def test_law_settings_round_trip_through_toml(name):
    """A law's settings, defaults and 20 random admissible ones, written as TOML and read back
    are equal; every key documents what it does."""
    cls = registry.law_entry(name).settings
    rng = np.random.default_rng(SEED + 1)
    assert toml_round_trip(cls(), name) == cls()
    for _ in range(20):
        s = cls.from_mapping(random_table(cls, rng))
        assert toml_round_trip(s, name) == s
    assert all(spec.doc for spec in cls.specs().values()), cls


@pytest.mark.parametrize("name", LAWS)
def test_law_gives_finite_velocities_of_the_right_shape(name):
    """Along a seeded random walk of admissible states (25 ticks of 4 ms), velocity_list gives
    4 finite Python floats and velocity the same numbers as an array of shape (4,)."""
    rng = np.random.default_rng(SEED + 2)
    q, _, xr, xdr = next(states(1, SEED + 2))
    ctl, twin = build(name, q), build(name, q)  # twin: velocity() on the same sequence
    for k in range(25):
        x = kinematics.forward(q, P)
        ctl.set_time(0.004 * k)
        twin.set_time(0.004 * k)
        qd = ctl.velocity_list(q.tolist(), x.tolist(), xr.tolist(), xdr.tolist())
        assert len(qd) == 4 and all(type(v) is float and math.isfinite(v) for v in qd)
        arr = twin.velocity(q, x, xr, xdr)
        assert arr.shape == (4,) and arr.dtype == float
        np.testing.assert_allclose(arr, qd, rtol=1e-12, atol=1e-15)
        step = rng.normal(0.0, 2e-4, 4)
        if kinematics.is_admissible(q + step, P):
            q = q + step
    report = ctl.report()
    assert report is None or isinstance(report, dict)


@pytest.mark.parametrize("name", LAWS)
def test_law_meets_its_stated_invariant(name):
    """On 30 seeded states (a fresh controller at each, first tick), the law's own invariant
    holds to 1e-10 relative: J qdot = the task rate, with its own Jacobian (INVARIANTS)."""
    if name not in INVARIANTS:
        pytest.fail(f"law {name!r} states no invariant: add it to INVARIANTS")
    for q, x, xr, xdr in states(30, SEED + 3):
        ctl = build(name, q)
        ctl.set_time(0.0)
        qd = np.array(ctl.velocity_list(q.tolist(), x.tolist(), xr.tolist(), xdr.tolist()))
        lhs, rhs = INVARIANTS[name](ctl, q, x, xr, xdr, qd)
        tol = 1e-10 * np.linalg.norm(rhs) + 1e-14 * np.linalg.norm(qd)  # rhs = 0: J n ~ eps
        assert np.linalg.norm(lhs - rhs) <= tol, (name, lhs, rhs)


# --- costs --------------------------------------------------------------------------------


def make(name: str, settings: Settings | None = None):
    """The cost by name from its settings (None: its defaults)."""
    entry = registry.cost_entry(name)
    return registry.make_cost(name, P, **(settings or entry.settings()).values())


@pytest.mark.parametrize("name", COSTS)
def test_cost_settings_round_trip_through_toml(name):
    """A cost's settings, defaults and 20 random admissible ones, written as TOML and read
    back are equal; the cost builds from them and every key documents what it does."""
    cls = registry.cost_entry(name).settings
    rng = np.random.default_rng(SEED + 4)
    for s in [cls()] + [cls.from_mapping(random_table(cls, rng)) for _ in range(20)]:
        text = tomlio.dumps({"controller": s.to_dict()})
        assert cls.from_mapping(tomllib.loads(text).get("controller", {})) == s
        assert make(name, s).name == name
    assert all(spec.doc for spec in cls.specs().values()), cls


@pytest.mark.parametrize("name", COSTS)
def test_cost_values_and_gradients_are_finite_of_the_right_shape(name):
    """value and gradient accept one q (a float, shape (4,)) or a batch ((n,), (n, 4)), and
    gradient_list gives gradient's numbers as 4 Python floats."""
    cost = make(name)
    Q = np.array([s[0] for s in states(40, SEED + 5)])
    h, g = cost.value(Q), cost.gradient(Q)
    assert (
        h.shape == (40,) and g.shape == (40, 4) and np.all(np.isfinite(h) & np.isfinite(g).all(1))
    )
    for q, hq, gq in zip(Q, h, g, strict=True):
        assert isinstance(cost.value(q), float) and cost.value(q) == pytest.approx(hq, rel=1e-12)
        gl = cost.gradient_list(q.tolist())
        assert len(gl) == 4 and all(type(v) is float for v in gl)
        np.testing.assert_allclose(gl, gq, rtol=1e-12, atol=1e-15 * np.abs(gq).max())


@pytest.mark.parametrize("name", COSTS)
def test_cost_gradient_matches_central_differences(name):
    """dh/dq equals central differences of h (step 1e-6 m) to 1e-6 of |grad h| on 40 seeded
    states inside the box."""
    cost = make(name)
    step = 1e-6
    for q, *_ in states(40, SEED + 6):
        fd = np.array([(cost.value(q + step * e) - cost.value(q - step * e)) / (2 * step)
                       for e in np.eye(4)])  # fmt: skip
        g = cost.gradient(q)
        np.testing.assert_allclose(g, fd, rtol=0, atol=1e-6 * np.abs(g).max())


def test_registry_is_what_the_contract_covers():
    """The parametrization saw the built-in laws and costs and the shipped plug-in."""
    laws = {"pinv", "gradient_projection", "sns", "global_plan", "shape_lag", "gravity_aware"}
    assert laws <= set(LAWS) and set(LAWS) <= set(INVARIANTS)
    assert {"joint_limits", "spring_energy", "distance_to_limits"} <= set(COSTS)

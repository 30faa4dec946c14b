"""Shared fixtures: parameter sets, seeded sampling, and an independent node construction.

The geometry helpers here are written from the paper's description (circle intersections of the
rhombus and of the isosceles trapezoid), not from ``controllers.model.kinematics``, so that tests
can compare the package against a second, independent construction.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from support import ALT_A, ALT_B, PARAM_SETS, SEED, circle_intersection, draw_admissible

# MuJoCo fixes its GL backend when first imported and tensegrity_sim chooses it (egl without a
# display): imported here, before any test module's own `import mujoco`, the choice holds
# whichever test file pytest collects first.
import tensegrity_sim  # noqa: F401
from controllers.model.params import Params


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--slow", action="store_true", default=False, help="also run tests marked slow"
    )


def pytest_configure(config: pytest.Config) -> None:
    """Hypothesis profiles: a few hundred examples per property in CI, 10 000 with --slow."""
    from hypothesis import HealthCheck, settings

    common = {"deadline": None, "suppress_health_check": [HealthCheck.function_scoped_fixture,
                                                          HealthCheck.too_slow]}  # fmt: skip
    settings.register_profile("ci", max_examples=200, **common)
    settings.register_profile("slow", max_examples=10_000, **common)
    settings.load_profile("slow" if config.getoption("--slow") else "ci")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--slow"):
        return
    skip = pytest.mark.skip(reason="slow test: run with --slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def params() -> Params:
    """Table 1 of the paper."""
    return Params()


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator (fresh for every test, so tests do not depend on their order)."""
    return np.random.default_rng(SEED)


@pytest.fixture
def param_sets() -> list[Params]:
    """The two alternative valid parameter sets (not Table 1)."""
    return [ALT_A, ALT_B]


@pytest.fixture(params=list(PARAM_SETS), ids=list(PARAM_SETS))
def any_params(request: pytest.FixtureRequest) -> Params:
    """Table 1 and each alternative set in turn."""
    return PARAM_SETS[request.param]


@pytest.fixture
def sample_q() -> Callable[..., np.ndarray]:
    """``sample_q(params, n, seed=SEED)`` -> (n, 4) seeded admissible configurations."""
    return draw_admissible


def independent_nodes(q, params: Params) -> dict[str, np.ndarray]:
    """Node positions of one configuration from first principles (paper Section 2).

    Bar cross: A1 = (-s/2, 0), B1 = (s/2, 0) with s from Eq. 1; A2 is where the side A1A2 = s
    meets the bar B1A2 = rho_b2, B2 where the bar A1B2 = rho_b1 meets the side B1B2 = s.
    Intermediate component: rigid, O_c = O_b + 2 lp along the normal of A2B2, A3B3 parallel to
    A2B2 and centred on O_c, |A3B3| = a from Eq. 2. Cable cross: A4 is where the cable
    A3A4 = rho_c1 meets the bar B3A4 = L, B4 where the bar A3B4 = L meets the cable B3B4 = rho_c2.
    """
    rb1, rb2, rc1, rc2 = (float(v) for v in q)
    L = params.L
    s = 0.5 * math.hypot(rb1, rb2)  # Eq. 1
    A1, B1 = np.array([-s / 2, 0.0]), np.array([s / 2, 0.0])
    A2 = circle_intersection(A1, s, B1, rb2)
    B2 = circle_intersection(A1, rb1, B1, s)
    Ob = 0.5 * (A2 + B2)
    ex = (B2 - A2) / math.dist(A2, B2)
    ey = np.array([-ex[1], ex[0]])
    Oc = Ob + 2.0 * params.lp * ey
    a = math.sqrt(L * L - rc1 * rc2)  # Eq. 2
    A3, B3 = Oc - 0.5 * a * ex, Oc + 0.5 * a * ex
    A4 = circle_intersection(A3, rc1, B3, L)
    B4 = circle_intersection(A3, L, B3, rc2)
    Om = 0.5 * (A4 + B4)
    return {
        "A1": A1,
        "B1": B1,
        "A2": A2,
        "B2": B2,
        "A3": A3,
        "B3": B3,
        "A4": A4,
        "B4": B4,
        "O0": 0.5 * (A1 + B1),
        "Ob": Ob,
        "Oc": Oc,
        "Om": Om,
    }


def independent_pose(q, params: Params) -> np.ndarray:
    """[x, y, phi] of O_m from independent_nodes: midpoint of A4B4 and atan2 of A4 -> B4."""
    n = independent_nodes(q, params)
    d = n["B4"] - n["A4"]
    return np.array([n["Om"][0], n["Om"][1], math.atan2(d[1], d[0])])


@pytest.fixture
def build_nodes() -> Callable[[np.ndarray, Params], dict[str, np.ndarray]]:
    """``build_nodes(q, params)`` -> dict of node positions by independent construction."""
    return independent_nodes


@pytest.fixture
def build_pose() -> Callable[[np.ndarray, Params], np.ndarray]:
    """``build_pose(q, params)`` -> [x, y, phi] by independent construction."""
    return independent_pose


@pytest.fixture(autouse=True)
def _registry_restored():
    """Laws and costs a test registers (e.g. a bundled scenario's ``plugins``) are removed
    afterwards, so every test sees the built-in set."""
    from controllers.laws import registry

    laws, costs = set(registry.law_names()), set(registry.cost_names())
    yield
    for name in set(registry.law_names()) - laws:
        registry.unregister_law(name)
    for name in set(registry.cost_names()) - costs:
        registry.unregister_cost(name)

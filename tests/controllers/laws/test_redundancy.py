"""Redundancy resolution: the closed-form 3x4 pseudo-inverse and null vector, and the
properties of the control laws of Eqs. 13-14 (task velocity, null-space term, limits).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import support

from controllers.errors import ConfigError, InadmissibleError
from controllers.laws.costs import JointLimitCost, SpringEnergyCost
from controllers.laws.redundancy import (
    CONTROLLERS,
    Controller,
    GradientProjectionController,
    GradientProjectionSettings,
    PinvSettings,
    PseudoInverseController,
    make_controller,
    null_vector,
    pinv_3x4,
)
from controllers.laws.units import PAPER_GAINS_SI
from controllers.model.kinematics import forward, jacobian
from controllers.model.linalg import null_terms, pinv_apply_terms
from controllers.model.params import Params

SEED = 14_2021  # every random draw in this module derives from this
N_CONFIGS = 200
P = Params()


def draw_admissible(params: Params, n: int, seed: int = SEED) -> np.ndarray:
    """n seeded admissible configurations [m] (this module's seed)."""
    return support.draw_admissible(params, n, seed)


def jacobians() -> np.ndarray:
    """The Jacobians at 200 admissible q plus 200 random dense 3x4 matrices, shape (400, 3, 4)."""
    rng = np.random.default_rng(SEED + 1)
    return np.concatenate(
        [jacobian(draw_admissible(P, N_CONFIGS), P), rng.normal(size=(200, 3, 4))]
    )


def cases(n: int = N_CONFIGS, seed: int = SEED):
    """(q, x, x_ref, xdot_ref): measured q, its pose, a reference a few mm / deg away."""
    rng = np.random.default_rng(seed + 2)
    for q in draw_admissible(P, n, seed):
        x = forward(q, P)
        x_ref = x + rng.normal(size=3) * np.array([5e-3, 5e-3, math.radians(3)])
        xdot_ref = rng.normal(size=3) * np.array([5e-3, 5e-3, 0.05])
        yield q, x, x_ref, xdot_ref


def rel(a: np.ndarray, b: np.ndarray) -> float:
    """Norm-wise relative difference |a - b| / |b|."""
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def eq13(**keys) -> PseudoInverseController:
    """Eq. 13 from SI scenario keys (the paper's gains unless P is given)."""
    return PseudoInverseController(P, support.si_settings("pinv", **keys))


def eq14(**keys) -> GradientProjectionController:
    """Eq. 14 from SI scenario keys (k in m^2/s for h_a; the paper's gains unless P is given)."""
    return GradientProjectionController(P, support.si_settings("gradient_projection", **keys))


# --- closed-form pseudo-inverse -----------------------------------------------------------------


def test_pinv_matches_numpy_pinv():
    """pinv_3x4 equals np.linalg.pinv to 1e-12 relative on Jacobians and random matrices."""
    for J in jacobians():
        assert rel(pinv_3x4(J), np.linalg.pinv(J)) <= 1e-12


def test_pinv_satisfies_the_moore_penrose_conditions():
    """X = pinv_3x4(J): J X J = J, X J X = X, J X and X J symmetric (to 1e-12 relative)."""
    for J in jacobians():
        X = pinv_3x4(J)
        assert rel(J @ X @ J, J) <= 1e-12
        assert rel(X @ J @ X, X) <= 1e-12
        JX, XJ = J @ X, X @ J
        assert np.linalg.norm(JX - JX.T) <= 1e-12 * np.linalg.norm(JX)
        assert np.linalg.norm(XJ - XJ.T) <= 1e-12 * np.linalg.norm(XJ)


def test_float_kernel_and_batch_match_the_one_matrix_path():
    """The per-tick float kernel J^+ v and the batch path give pinv_3x4's numbers on one J."""
    Js = jacobians()
    batch = pinv_3x4(Js)
    rng = np.random.default_rng(SEED + 3)
    for J, Xb in zip(Js, batch, strict=True):
        X = pinv_3x4(J)
        np.testing.assert_allclose(Xb, X, rtol=1e-15, atol=0)
        v = rng.normal(size=3)
        np.testing.assert_allclose(
            pinv_apply_terms(J.ravel().tolist(), *v.tolist(), 0.0),
            X @ v,
            rtol=1e-12,
            atol=1e-15 * np.linalg.norm(X @ v),
        )


def test_damped_least_squares_formula():
    """With damping lam, pinv_3x4 = V diag(s / (s^2 + lam^2)) U^T from the SVD J = U S V^T."""
    for J in jacobians():
        U, sv, Vt = np.linalg.svd(J, full_matrices=False)
        for lam in (1e-3, 0.1, 1.0):
            ref = Vt.T @ np.diag(sv / (sv**2 + lam**2)) @ U.T
            assert rel(pinv_3x4(J, damping=lam), ref) <= 1e-12


def test_dls_tends_to_pinv_as_damping_vanishes():
    """|J^+_lam - J^+| decreases monotonically and like lam^2 as lam -> 0."""
    for J in jacobians()[:N_CONFIGS]:
        X = pinv_3x4(J)
        lams = [1e-1, 1e-2, 1e-3, 1e-4]
        errs = [np.linalg.norm(pinv_3x4(J, damping=lam) - X) for lam in lams]
        assert all(e1 > e2 for e1, e2 in itertools.pairwise(errs))
        ratios = [e / lam**2 for e, lam in zip(errs[1:], lams[1:], strict=True)]
        assert max(ratios) / min(ratios) < 1.05  # second order in lam
        assert errs[-1] <= 1e-6 * np.linalg.norm(X)


def test_pinv_rejects_singular_and_bad_shapes():
    """A rank-deficient J needs damping; a non-3x4 input raises ValueError."""
    J = np.array([[1.0, 2, 3, 4], [2, 4, 6, 8], [0, 0, 1, 1]])
    with pytest.raises(ValueError, match="damping"):
        pinv_3x4(J)
    X = pinv_3x4(J, damping=1e-3)
    assert np.all(np.isfinite(X))
    with pytest.raises(ZeroDivisionError):
        pinv_apply_terms(J.ravel().tolist(), 1.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"\(3, 4\)"):
        pinv_3x4(np.zeros((4, 3)))
    with pytest.raises(ConfigError, match="damping"):
        pinv_3x4(J, damping=-1.0)


# --- null vector --------------------------------------------------------------------------------


def test_null_vector_spans_the_null_space():
    """n = null_vector(J): J n = 0, |n| = 1, n n^T = I - J^+ J, det([J; n]) > 0."""
    for J in jacobians():
        n = null_vector(J)
        assert np.linalg.norm(J @ n) <= 1e-14 * np.linalg.norm(J)
        assert abs(np.linalg.norm(n) - 1.0) <= 1e-15
        proj = np.eye(4) - np.linalg.pinv(J) @ J
        assert np.max(np.abs(np.outer(n, n) - proj)) <= 1e-12
        assert np.linalg.det(np.vstack([J, n])) > 0


def test_null_vector_float_kernel_and_batch_match():
    """The per-tick float kernel and the batch path equal null_vector on one J."""
    Js = jacobians()
    batch = null_vector(Js)
    for J, nb in zip(Js, batch, strict=True):
        n = null_vector(J)
        np.testing.assert_allclose(nb, n, rtol=0, atol=1e-16)
        np.testing.assert_allclose(null_terms(J.ravel().tolist()), n, rtol=0, atol=1e-16)


def test_null_vector_rejects_rank_deficient():
    """A rank-2 J has no unique null vector: ValueError."""
    with pytest.raises(ValueError, match="rank"):
        null_vector(np.array([[1.0, 2, 3, 4], [2, 4, 6, 8], [0, 0, 1, 1]]))


# --- the control laws ---------------------------------------------------------------------------


def reference_law(q, x, x_ref, xdot_ref, gains, k, cost, feedforward) -> np.ndarray:
    """Eqs. 13-14 with numpy.linalg: J^+ (P (x - x*) + xdot*) - k (I - J^+ J) grad h."""
    J = jacobian(q, P)
    Jp = np.linalg.pinv(J)
    v = -np.diag(gains) @ (x - x_ref) + (xdot_ref if feedforward else 0.0)
    out = Jp @ v
    if k:
        out = out - k * (np.eye(4) - Jp @ J) @ cost.gradient(q)
    return out


@pytest.mark.parametrize("feedforward", [False, True])
@pytest.mark.parametrize("cost_cls", [JointLimitCost, SpringEnergyCost])
def test_laws_match_a_numpy_reference(feedforward, cost_cls):
    """Both controllers equal Eqs. 13-14 written with numpy.linalg.pinv (1e-12 relative)."""
    cost = cost_cls(P)
    k = 1.0 if cost_cls is JointLimitCost else 1e-3
    ctrl = {
        0.0: eq13(feedforward=feedforward),
        k: eq14(k=k, cost=cost.name, feedforward=feedforward),
    }
    for q, x, x_ref, xdot_ref in cases():
        for kk, c in ctrl.items():
            ref = reference_law(q, x, x_ref, xdot_ref, PAPER_GAINS_SI, kk, cost, feedforward)
            assert rel(c.velocity(q, x, x_ref, xdot_ref), ref) <= 1e-12


def test_zero_error_without_null_term_gives_zero_velocity():
    """Eq. 13 with x = x* (no feed-forward): qdot = 0 exactly."""
    c = PseudoInverseController(P)
    g = eq14(k=0.0)
    for q, x, _, _ in cases():
        assert np.all(c.velocity(q, x, x) == 0.0)
        assert np.all(g.velocity(q, x, x) == 0.0)


@pytest.mark.parametrize("cost_cls", [JointLimitCost, SpringEnergyCost])
def test_null_space_term_leaves_the_task_and_decreases_h(cost_cls):
    """Eq. 14 with x = x*: J qdot = 0 and grad h . qdot = -k (n . grad h)^2 <= 0."""
    cost = cost_cls(P)
    k = 1.0 if cost_cls is JointLimitCost else 1e-3
    c = eq14(k=k, cost=cost.name)
    for q, x, _, _ in cases():
        qd = c.velocity(q, x, x)
        J = jacobian(q, P)
        assert np.linalg.norm(J @ qd) <= 1e-14 * np.linalg.norm(J) * np.linalg.norm(qd)
        g = cost.gradient(q)
        s = null_vector(J) @ g
        assert g @ qd <= 0.0
        assert g @ qd == pytest.approx(-k * s * s, rel=1e-12)


@pytest.mark.parametrize("damping", [0.0, 1e-3])
def test_task_velocity_is_the_commanded_one(damping):
    """J qdot = P (x - x*) (+ xdot* with feed-forward), whatever k; exactly without damping."""
    for ff in (False, True):
        laws = [
            eq13(feedforward=ff, damping=damping),
            eq14(k=1.0, feedforward=ff, damping=damping),
            eq14(k=2e-3, cost="spring_energy", feedforward=ff, damping=damping),
        ]
        for q, x, x_ref, xdot_ref in cases():
            target = -np.asarray(PAPER_GAINS_SI) * (x - x_ref) + (xdot_ref if ff else 0.0)
            J = jacobian(q, P)
            for c in laws:
                xd = J @ c.velocity(q, x, x_ref, xdot_ref)
                if damping == 0.0:
                    assert rel(xd, target) <= 1e-12
                else:  # DLS: J J^T (J J^T + lam^2 I)^-1 target
                    A = J @ J.T
                    assert rel(xd, A @ np.linalg.solve(A + damping**2 * np.eye(3), target)) <= 1e-11


def test_pinv_velocity_has_no_null_space_component():
    """Eq. 13 gives the minimum-norm qdot: n . qdot = 0."""
    c = eq13(feedforward=True)
    for q, x, x_ref, xdot_ref in cases():
        qd = c.velocity(q, x, x_ref, xdot_ref)
        assert abs(null_vector(jacobian(q, P)) @ qd) <= 1e-14 * np.linalg.norm(qd)


def test_controller_dls_tends_to_pinv():
    """The damped controller's qdot converges to the undamped one as lambda -> 0."""
    for q, x, x_ref, _ in cases(50):
        ref = GradientProjectionController(P).velocity(q, x, x_ref)
        errs = [
            np.linalg.norm(eq14(damping=lam).velocity(q, x, x_ref) - ref)
            for lam in (1e-1, 1e-2, 1e-3, 1e-4)
        ]
        assert all(e1 > e2 for e1, e2 in itertools.pairwise(errs))
        assert errs[-1] <= 1e-6 * np.linalg.norm(ref)


@pytest.mark.parametrize("limit", [1e-3, (1e-3, 2e-3, 5e-4, 5e-4)])
def test_speed_limit_scales_uniformly(limit):
    """With a speed limit, |qdot_i| <= limit_i and qdot is the free one scaled by c in (0, 1]."""
    vmax = np.broadcast_to(np.asarray(limit, dtype=float), (4,))
    free = eq14(k=1.0)
    capped = eq14(k=1.0, speed_limit=limit)
    active = 0
    for q, x, x_ref, _ in cases():
        a = free.velocity(q, x, x_ref)
        b = capped.velocity(q, x, x_ref)
        assert np.all(np.abs(b) <= vmax)
        c = float(b @ a / (a @ a))
        assert 0 < c <= 1
        np.testing.assert_allclose(b, c * a, rtol=1e-15, atol=1e-18)
        if np.all(np.abs(a) <= vmax):
            assert np.array_equal(a, b)  # untouched below the limit
        else:
            active += 1
            assert np.max(np.abs(b) / vmax) == pytest.approx(1.0, rel=1e-15)
    assert active > N_CONFIGS // 2  # the limit really acted in most cases


@pytest.mark.parametrize(
    "settings",
    [
        {},
        {"feedforward": True},
        {"damping": 0.01},
        {"speed_limit": 1e-3},
        {"P": (1.0, 3.0, 2.0)},
    ],
)
def test_zero_k_gradient_projection_is_pinv_bit_for_bit(settings):
    """GradientProjectionController(k=0) returns exactly PseudoInverseController's qdot."""
    a = eq13(**settings)
    b = eq14(k=0.0, cost="spring_energy", **settings)
    for q, x, x_ref, xdot_ref in cases():
        assert np.array_equal(a.velocity(q, x, x_ref, xdot_ref), b.velocity(q, x, x_ref, xdot_ref))


def test_velocity_list_equals_velocity():
    """The pure-float entry point returns the same numbers as velocity()."""
    c = eq14(feedforward=True)
    for q, x, x_ref, xdot_ref in cases(50):
        fast = c.velocity_list(q.tolist(), x.tolist(), x_ref.tolist(), xdot_ref.tolist())
        assert all(type(v) is float for v in fast)
        assert np.array_equal(np.array(fast), c.velocity(q, x, x_ref, xdot_ref))


def test_closed_loop_converges_exponentially():
    """Integrating Eq. 14 on the model, each task error decays like exp(-g t)."""
    gains = (2.0, 3.0, 5.0)
    c = eq14(P=gains, k=1.0)
    q = np.array([0.30, 0.28, 0.09, 0.10])
    x_ref = forward(q, P) + np.array([2e-3, -1e-3, math.radians(1.0)])
    e0 = forward(q, P) - x_ref
    dt, steps = 1e-4, 5000  # 0.5 s, explicit Euler
    for _ in range(steps):
        q = q + dt * c.velocity(q, forward(q, P), x_ref)
    e = forward(q, P) - x_ref
    expected = e0 * (1 - np.asarray(gains) * dt) ** steps  # the discrete exponential
    # J qdot = P e holds exactly, so only the Euler step's second-order terms remain (~1e-5)
    np.testing.assert_allclose(e, expected, rtol=1e-4, atol=0)


def test_feedforward_needs_xdot_ref():
    """With feedforward=True, a missing xdot_ref is an error, not a silent zero."""
    q, x, x_ref, _ = next(cases(1))
    with pytest.raises(ValueError, match="xdot_ref"):
        eq13(feedforward=True).velocity(q, x, x_ref)


def test_outside_the_model_domain_raises_inadmissible():
    """A measured q where the cable cross cannot close raises InadmissibleError (not math)."""
    q = np.array([0.3, 0.3, 0.3, 0.3])  # rho_c1 rho_c2 > L^2
    with pytest.raises(InadmissibleError, match="cable cross"):
        GradientProjectionController(P).velocity(q, np.zeros(3), np.zeros(3))


def test_controllers_satisfy_the_protocol():
    """Both controllers are Controller instances and return shape-(4,) float arrays."""
    q, x, x_ref, xdot_ref = next(cases(1))
    for c in (PseudoInverseController(P), GradientProjectionController(P)):
        assert isinstance(c, Controller)
        out = c.velocity(q, x, x_ref, xdot_ref)
        assert out.shape == (4,) and out.dtype == float


# --- factory and validation ---------------------------------------------------------------------


def test_make_controller_builds_both_laws():
    """make_controller maps "pinv" to Eq. 13 and "gradient_projection" to Eq. 14, from a table
    of scenario keys or from a settings object (kept as given), and the defaults otherwise."""
    a = make_controller("pinv", P, {"units": "si", "P": (1.0, 1.0, 1.0), "speed_limit": 0.01})
    assert type(a) is PseudoInverseController and a.gains == (1.0, 1.0, 1.0)
    assert a.speed_limit == (0.01,) * 4 and a.k == 0.0 and a.cost is None
    b = make_controller(
        "gradient_projection", P, {"units": "si", "k": 0.5, "cost": "joint_limits", "p1": 2.0}
    )
    assert type(b) is GradientProjectionController
    assert b.k == 0.5 and b.cost == JointLimitCost(P, p1=2.0)
    paper = GradientProjectionSettings(k=5e5)  # mm^2/s
    c = make_controller("gradient_projection", P, paper)
    assert c.settings is paper and c.k == 0.5
    assert make_controller("gradient_projection", P).cost == JointLimitCost(P)
    assert set(CONTROLLERS) == {"pinv", "gradient_projection", "global_plan", "sns", "shape_lag",
                                "tension_qp"}  # fmt: skip


def test_make_controller_unknown_name_lists_valid_names():
    """An unknown controller name raises ConfigError listing both valid names."""
    names = "global_plan, gradient_projection, pinv, shape_lag, sns"
    with pytest.raises(ConfigError, match=rf"'qp'.*{names}"):
        make_controller("qp", P)


def test_make_controller_unknown_setting_lists_valid_settings():
    """An unknown key or input raises ConfigError naming it and listing the valid ones."""
    with pytest.raises(ConfigError) as err:
        make_controller("pinv", P, {"k": 1.0})
    msg = str(err.value)
    assert "controller.k: unknown key" in msg
    for name in ("units", "P", "feedforward", "damping", "speed_limit"):
        assert name in msg
    with pytest.raises(ConfigError, match=r"controller\.gain: unknown key.*cost, k, p1, p2"):
        make_controller("gradient_projection", P, {"gain": 1.0})
    with pytest.raises(ConfigError, match=r"controller\.cost = 'nope'.*'joint_limits'"):
        make_controller("gradient_projection", P, {"cost": "nope"})
    with pytest.raises(ConfigError, match=r"unknown input\(s\) 'k'.*keys go in settings"):
        make_controller("pinv", P, k=1.0)
    with pytest.raises(ConfigError, match="expected a GradientProjectionSettings"):
        make_controller("gradient_projection", P, PinvSettings())
    with pytest.raises(ConfigError, match="expected a GradientProjectionSettings"):
        GradientProjectionController(P, PinvSettings())


@pytest.mark.parametrize(
    "settings",
    [
        {"P": (2.0, 2.0)},
        {"P": (2.0, -2.0, 1.0)},
        {"P": (2.0, math.nan, 1.0)},
        {"damping": -0.1},
        {"speed_limit": -1.0},
        {"speed_limit": (1.0, 1.0, 1.0)},
        {"speed_limit": (1.0, 0.0, 1.0, 1.0)},
        {"feedforward": 1},
        {"k": -1.0},
        {"k": math.inf},
        {"cost": "nope"},
    ],
)
def test_bad_settings_raise_config_error(settings):
    """Out-of-range or mistyped keys raise ConfigError naming the key, whether the settings
    are read from a table or built in code (frozen settings validate themselves)."""
    key = next(iter(settings))
    with pytest.raises(ConfigError, match=rf"controller\.{key} = "):
        GradientProjectionSettings.from_mapping(settings)
    with pytest.raises(ConfigError, match=rf"^{key} = "):
        GradientProjectionSettings(**settings)

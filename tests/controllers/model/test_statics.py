"""Statics: the paper's stability claim (Eqs. 1-4), energy derivatives, tensions, equilibrium."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from controllers.model import kinematics, statics

FD_STEP = 1e-7  # [m] central differences of energies


def _box_grid(lo: float, hi: float, n: int) -> np.ndarray:
    g = np.linspace(lo, hi, n)
    A, B = np.meshgrid(g, g)
    return np.stack([A.ravel(), B.ravel()], axis=-1)


def _bar_grid(p, n: int = 31) -> np.ndarray:
    """Admissible (rho_b1, rho_b2) on an n x n grid of the bar box (spring range enforced)."""
    q1 = _box_grid(p.rho_b_min, p.rho_b_max, n)
    s = 0.5 * np.hypot(q1[:, 0], q1[:, 1])
    return q1[(s >= p.l0b) & (s <= p.l0b + p.delta_eb)]


def _cable_grid(p, n: int = 31) -> np.ndarray:
    """(rho_c1, rho_c2) on an n x n grid of the cable box (all admissible, see test_kinematics)."""
    return _box_grid(p.rho_c_min, p.rho_c_max, n)


def _fd_grad(f, x: np.ndarray, h: float = FD_STEP) -> np.ndarray:
    g = np.empty(x.size)
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = h
        g[j] = (f(x + e) - f(x - e)) / (2 * h)
    return g


# --- Eq. 3: gradient zero and Hessian positive definite at Eqs. 1-2 --------------------------


def test_energy_gradient_vanishes_at_eq1_eq2(any_params, sample_q):
    """dU1/dq_u1 and dU2/dq_u2 are zero (to 1e-12 K l0) at the configurations of Eqs. 1-2."""
    p = any_params
    qs = sample_q(p, 150)
    q1s = np.vstack([qs[:, :2], _bar_grid(p)])
    q2s = np.vstack([qs[:, 2:], _cable_grid(p)])
    mid = 0.5 * (np.asarray(p.q_min) + np.asarray(p.q_max))
    for q1 in q1s:
        qu1, _ = statics.analytic_unconstrained(np.r_[q1, mid[2:]], p)
        g = statics.energy_gradient(1, q1, qu1, p)
        assert g.shape == (3,)
        assert np.max(np.abs(g)) <= 1e-12 * p.K * p.l0b
    for q2 in q2s:
        _, qu2 = statics.analytic_unconstrained(np.r_[mid[:2], q2], p)
        g = statics.energy_gradient(2, q2, qu2, p)
        assert g.shape == (1,)
        assert np.max(np.abs(g)) <= 1e-12 * p.K * p.l0c


def test_energy_gradient_is_not_zero_off_eq1_eq2(params):
    """The zero-gradient test discriminates: a non-rhombus or a wrong a has gradient ~K*offset."""
    p = params
    q = np.array([0.30, 0.26, 0.10, 0.07])
    qu1, qu2 = statics.analytic_unconstrained(q, p)
    for j in range(3):
        g = statics.energy_gradient(1, q[:2], qu1 + 1e-3 * np.eye(3)[j], p)
        assert np.max(np.abs(g)) > 0.1 * p.K * 1e-3
    g = statics.energy_gradient(2, q[2:], qu2 + 1e-3, p)
    assert abs(g[0]) > 0.1 * p.K * 1e-3


def test_energy_hessian_positive_definite_over_the_box(any_params, sample_q):
    """The Hessians of U1 and U2 at Eqs. 1-2 are positive definite over the admissible box."""
    p = any_params
    qs = sample_q(p, 100)
    q1s = np.vstack([qs[:, :2], _bar_grid(p)])
    q2s = np.vstack([qs[:, 2:], _cable_grid(p)])
    lam1 = []
    for q1 in q1s:
        qu1 = np.full(3, 0.5 * math.hypot(*q1))
        H = statics.energy_hessian(1, q1, qu1, p)
        assert H.shape == (3, 3)
        np.testing.assert_array_equal(H, H.T)
        lam1.append(np.linalg.eigvalsh(H).min())
    lam2 = []
    for q2 in q2s:
        qu2 = np.array([math.sqrt(p.L**2 - q2[0] * q2[1])])
        H = statics.energy_hessian(2, q2, qu2, p)
        assert H.shape == (1, 1)
        lam2.append(H[0, 0])
    # The smallest eigenvalue is a sizeable fraction of K, far above the Hessian's ~1e-6 K noise.
    assert min(lam1) > 0.1 * p.K
    assert min(lam2) > 0.1 * p.K


def test_energy_hessian_matches_finite_differences_of_energy(params):
    """energy_hessian equals second central differences of U1, U2 (independent of the gradient)."""
    p = params
    q = np.array([0.30, 0.26, 0.10, 0.07])
    qu1, qu2 = statics.analytic_unconstrained(q, p)
    h = 1e-4
    for cross, qi, qu, U in (
        (1, q[:2], qu1, statics.energy_bar_cross),
        (2, q[2:], qu2, statics.energy_cable_cross),
    ):
        n = qu.size
        H = np.empty((n, n))
        for i in range(n):
            for j in range(n):
                ei, ej = h * np.eye(n)[i], h * np.eye(n)[j]
                H[i, j] = (
                    U(qi, qu + ei + ej, p)
                    - U(qi, qu + ei - ej, p)
                    - U(qi, qu - ei + ej, p)
                    + U(qi, qu - ei - ej, p)
                ) / (4 * h * h)
        np.testing.assert_allclose(statics.energy_hessian(cross, qi, qu, p), H, atol=1e-4 * p.K)


def _minimise(energy, qi, x0: np.ndarray, grad, l0: float, p):
    """BFGS on lengths scaled by l0 and energy scaled by K l0^2 (well conditioned)."""
    scale = p.K * l0 * l0

    def f(z):
        return energy(qi, z * l0, p) / scale

    def g(z):
        return grad(z * l0) * l0 / scale

    with np.errstate(invalid="ignore"):
        r = minimize(f, x0 / l0, jac=g, method="BFGS", options={"gtol": 1e-12})
    return r.x * l0


def test_numerical_minimum_is_eq1_eq2(any_params, sample_q, rng):
    """Minimising U1 over q_u1 and U2 over q_u2 from perturbed starts lands on Eqs. 1-2 (1e-7 m)."""
    p = any_params
    for q in sample_q(p, 60):
        qu1, qu2 = statics.analytic_unconstrained(q, p)
        x0 = qu1 + rng.uniform(-0.01, 0.01, 3)
        assert np.max(np.abs(x0 - qu1)) > 1e-3
        x1 = _minimise(
            statics.energy_bar_cross,
            q[:2],
            x0,
            lambda u, q=q: statics.energy_gradient(1, q[:2], u, p),
            p.l0b,
            p,
        )
        assert np.max(np.abs(x1 - qu1)) <= 1e-7
        x0 = qu2 + rng.uniform(-0.01, 0.01, 1)
        x2 = _minimise(
            statics.energy_cable_cross,
            q[2:],
            x0,
            lambda u, q=q: statics.energy_gradient(2, q[2:], u, p),
            p.l0c,
            p,
        )
        assert abs(x2[0] - qu2[0]) <= 1e-7


@pytest.mark.slow
def test_gradient_free_minimum_is_eq1_eq2(any_params, sample_q, rng):
    """Nelder-Mead (energy values only, no package derivative) also lands on Eqs. 1-2."""
    p = any_params
    opts = {"xatol": 1e-12, "fatol": 1e-20, "maxiter": 20000, "maxfev": 40000}
    for q in sample_q(p, 30, seed=11):
        qu1, qu2 = statics.analytic_unconstrained(q, p)
        with np.errstate(invalid="ignore"):
            r1 = minimize(
                lambda u, q=q: statics.energy_bar_cross(q[:2], u, p),
                qu1 + rng.uniform(-0.01, 0.01, 3),
                method="Nelder-Mead",
                options=opts,
            )
            r2 = minimize(
                lambda u, q=q: statics.energy_cable_cross(q[2:], u, p),
                qu2 + rng.uniform(-0.01, 0.01, 1),
                method="Nelder-Mead",
                options=opts,
            )
        assert np.max(np.abs(r1.x - qu1)) <= 1e-7
        assert abs(r2.x[0] - qu2[0]) <= 1e-7


def test_equilibrium_shape_independent_of_stiffness_and_free_length(params, sample_q, rng):
    """Changing K, l0b, l0c, delta at fixed q moves nothing: the minimiser stays at Eqs. 1-2."""
    variants = [
        params,
        params.replace(K=40.0),
        params.replace(K=900.0, l0b=0.125, delta_eb=0.2, l0c=0.09, delta_ec=0.11),
    ]
    for q in sample_q(params, 8, seed=5):
        qu1, qu2 = statics.analytic_unconstrained(q, params)
        x0_1 = qu1 + rng.uniform(-0.01, 0.01, 3)
        x0_2 = qu2 + rng.uniform(-0.01, 0.01, 1)
        for p in variants:
            x1 = _minimise(
                statics.energy_bar_cross,
                q[:2],
                x0_1,
                lambda u, q=q, p=p: statics.energy_gradient(1, q[:2], u, p),
                p.l0b,
                p,
            )
            x2 = _minimise(
                statics.energy_cable_cross,
                q[2:],
                x0_2,
                lambda u, q=q, p=p: statics.energy_gradient(2, q[2:], u, p),
                p.l0c,
                p,
            )
            assert np.max(np.abs(x1 - qu1)) <= 1e-7
            assert abs(x2[0] - qu2[0]) <= 1e-7


# --- derivatives -----------------------------------------------------------------------------


def test_complex_step_gradient_matches_finite_differences(any_params, sample_q, rng):
    """energy_gradient (complex step) equals central differences of U1, U2 off equilibrium."""
    p = any_params
    for q in sample_q(p, 60):
        qu1, qu2 = statics.analytic_unconstrained(q, p)
        u1 = qu1 + rng.uniform(-0.005, 0.005, 3)
        u2 = qu2 + rng.uniform(-0.005, 0.005, 1)
        g1 = statics.energy_gradient(1, q[:2], u1, p)
        g2 = statics.energy_gradient(2, q[2:], u2, p)
        fd1 = _fd_grad(lambda u, q=q: statics.energy_bar_cross(q[:2], u, p), u1)
        fd2 = _fd_grad(lambda u, q=q: statics.energy_cable_cross(q[2:], u, p), u2)
        np.testing.assert_allclose(g1, fd1, rtol=0, atol=1e-7 * p.K * p.l0b)
        np.testing.assert_allclose(g2, fd2, rtol=0, atol=1e-7 * p.K * p.l0c)


def test_energy_gradient_rejects_unknown_cross(params):
    """Only crosses 1 and 2 exist."""
    with pytest.raises(ValueError, match="cross must be 1"):
        statics.energy_gradient(3, np.zeros(2), np.zeros(1), params)


def test_potential_energy_is_u1_plus_u2_at_eq1_eq2(any_params, sample_q):
    """potential_energy(q) = U1(q1, Eq. 1) + U2(q2, Eq. 2), single and batch."""
    p = any_params
    qs = sample_q(p, 200)
    batch = statics.potential_energy(qs, p)
    assert batch.shape == (200,)
    for i, q in enumerate(qs):
        qu1, qu2 = statics.analytic_unconstrained(q, p)
        ref = statics.energy_bar_cross(q[:2], qu1, p) + statics.energy_cable_cross(q[2:], qu2, p)
        assert statics.potential_energy(q, p) == pytest.approx(ref, rel=1e-12, abs=1e-15)
        assert batch[i] == pytest.approx(ref, rel=1e-12, abs=1e-15)


def test_potential_energy_gradient_matches_finite_differences(any_params, sample_q):
    """potential_energy_gradient equals central differences of potential_energy (300 configs)."""
    p = any_params
    qs = sample_q(p, 300)
    batch = statics.potential_energy_gradient(qs, p)
    assert batch.shape == (300, 4)
    for i, q in enumerate(qs):
        g = statics.potential_energy_gradient(q, p)
        fd = _fd_grad(lambda x: statics.potential_energy(x, p), q)
        np.testing.assert_allclose(g, fd, rtol=0, atol=1e-7 * p.K * p.l0b)
        np.testing.assert_allclose(batch[i], g, rtol=0, atol=1e-13)


def test_potential_energy_gradient_is_minus_actuator_tensions(any_params, sample_q):
    """Virtual work: dU/drho = -(axial force) of each actuated bar and cable."""
    p = any_params
    qs = sample_q(p, 200)
    t = statics.tensions(qs, p)
    actuators = np.column_stack([t.bars[:, 0], t.bars[:, 1], t.cables[:, 0], t.cables[:, 1]])
    np.testing.assert_allclose(
        statics.potential_energy_gradient(qs, p), -actuators, rtol=1e-12, atol=1e-12
    )


# --- tensions and node equilibrium -----------------------------------------------------------


def test_tensions_have_tensegrity_signs(any_params, sample_q):
    """Springs and cables pull (>= 0) and bars push (<= 0) at every admissible configuration."""
    p = any_params
    qs = sample_q(p, 500)
    t = statics.tensions(qs, p)
    assert t.springs.shape == (500, 6) and t.cables.shape == (500, 2) and t.bars.shape == (500, 4)
    assert np.all(t.springs >= 0)
    assert np.all(t.cables >= 0)
    assert np.all(t.bars <= 0)
    # ...strictly, except where a spring sits exactly at its free length
    assert np.all(t.cables > 0) and np.all(t.bars < 0)
    np.testing.assert_allclose(
        t.springs[:, 0], p.K * (kinematics.spring_lengths(qs, p)[:, 0] - p.l0b)
    )


def test_tensions_batch_equals_single(params, sample_q):
    """tensions on a batch equals per-row calls."""
    qs = sample_q(params, 50)
    t = statics.tensions(qs, params)
    for i, q in enumerate(qs):
        ti = statics.tensions(q, params)
        for field in ("springs", "cables", "bars"):
            np.testing.assert_allclose(getattr(ti, field), getattr(t, field)[i], atol=1e-13)


# member name -> (node, node, (field, index) in statics.Tensions)
_MEMBERS = {
    "spring A1B1": ("A1", "B1", ("springs", 0)),
    "spring A2B2": ("A2", "B2", ("springs", 1)),
    "spring A1A2": ("A1", "A2", ("springs", 2)),
    "spring B1B2": ("B1", "B2", ("springs", 3)),
    "bar A1B2": ("A1", "B2", ("bars", 0)),
    "bar B1A2": ("B1", "A2", ("bars", 1)),
    "spring A3B3": ("A3", "B3", ("springs", 4)),
    "spring A4B4": ("A4", "B4", ("springs", 5)),
    "cable A3A4": ("A3", "A4", ("cables", 0)),
    "cable B3B4": ("B3", "B4", ("cables", 1)),
    "bar A3B4": ("A3", "B4", ("bars", 2)),
    "bar B3A4": ("B3", "A4", ("bars", 3)),
}


def _node_residual(n: dict, t: statics.Tensions) -> float:
    """Largest |sum of member forces| over the 8 nodes [N]; no rail or support force added."""
    net = {k: np.zeros(2) for k in ("A1", "B1", "A2", "B2", "A3", "B3", "A4", "B4")}
    for i, j, (field, idx) in _MEMBERS.values():
        force = getattr(t, field)[idx]
        u = (n[j] - n[i]) / math.dist(n[i], n[j])  # unit vector from i toward j
        net[i] += force * u
        net[j] -= force * u
    return max(float(np.max(np.abs(f))) for f in net.values())


def test_nodes_in_equilibrium_without_rail_forces(any_params, sample_q, build_nodes):
    """Member forces alone balance at all 8 nodes (1e-9 N): the rails carry no load."""
    p = any_params
    worst = max(_node_residual(build_nodes(q, p), statics.tensions(q, p)) for q in sample_q(p, 200))
    assert worst <= 1e-9


def test_equilibrium_check_detects_wrong_tensions(params, build_nodes):
    """The residual is > 1e-3 N if any one member's force is off by 1 % (the check has teeth)."""
    q = np.array([0.30, 0.26, 0.10, 0.07])
    n = build_nodes(q, params)
    t = statics.tensions(q, params)
    assert _node_residual(n, t) <= 1e-9
    for field, idx in (m[2] for m in _MEMBERS.values()):
        arrays = {f: getattr(t, f).copy() for f in ("springs", "cables", "bars")}
        arrays[field][idx] *= 1.01
        assert _node_residual(n, statics.Tensions(**arrays)) > 1e-3

"""Forward kinematics, Jacobian and admissibility against independent constructions.

The reference geometry is the circle-intersection construction of ``conftest.independent_nodes``;
the paper's printed Jacobian (Eqs. 8-10) is transcribed here verbatim so that each printed
expression can be tested on its own.
"""

from __future__ import annotations

import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import controllers
from controllers.model import kinematics
from controllers.model.kinematics import forward, jacobian

FD_STEP = 1e-6  # [m] central differences: truncation ~1e-12 relative, round-off ~1e-10


def _fd_jacobian(q: np.ndarray, params) -> np.ndarray:
    """Central finite differences of forward() at one configuration, shape (3, 4)."""
    cols = []
    for e in np.eye(4) * FD_STEP:
        cols.append((forward(q + e, params) - forward(q - e, params)) / (2 * FD_STEP))
    return np.column_stack(cols)


def _paper_jacobian(q, L: float, e3: str) -> np.ndarray:
    """Eqs. 8-10 transcribed from the paper; e3 = 'printed' or 'corrected'."""
    rb1, rb2, rc1, rc2 = (float(v) for v in q)
    s = 0.5 * math.sqrt(rb1**2 + rb2**2)  # L_A1B1, Eq. 1
    a = math.sqrt(L**2 - rc1 * rc2)  # L_A3B3, Eq. 2
    W = math.sqrt(4 * L**2 - (rc1 + rc2) ** 2)

    def E1(ri, rj):
        return 4 * L**2 * ri - 3 * rj * ri**2 - rj**3

    def E2(ri, rj):
        return 8 * L**4 - 4 * ri * L**2 * (ri + 3 * rj) + rj * (3 * ri - rj) * (ri + rj) ** 2

    def E3(ri, rj):
        root = math.sqrt(1 - (ri - rj) ** 2 / (4 * a**2))
        if e3 == "printed":
            return 8 * a**2 * (1 - ri * (ri - rj) / (2 * a**2)) / root
        return 8 * a**2 * (1 + rj * (ri - rj) / (2 * a**2)) / root

    Jb = np.array(
        [
            [rb1 * (rb1**2 + 3 * rb2**2) / 2, -rb2 * (3 * rb1**2 + rb2**2) / 2],
            [rb2**3, rb1**3],
            [0.0, 0.0],
        ]
    ) / (8 * s**3)
    Jc = np.array(
        [
            [E1(rc1, rc2), -E1(rc2, rc1)],
            [E2(rc1, rc2) / W, E2(rc2, rc1) / W],
            [-E3(rc1, rc2), E3(rc2, rc1)],
        ]
    ) / (8 * a**3)
    return np.hstack([Jb, Jc])


# --- forward kinematics vs the independent construction -------------------------------------


def test_independent_construction_closes(any_params, sample_q, build_nodes):
    """Eq. 1 closes a rhombus and Eq. 2 an isosceles trapezoid with the required lengths."""
    p = any_params
    for q in sample_q(p, 100):
        n = build_nodes(q, p)
        rb1, rb2, rc1, rc2 = q
        s = 0.5 * math.hypot(rb1, rb2)
        a = math.sqrt(p.L**2 - rc1 * rc2)
        d = {k: math.dist(n[k[:2]], n[k[2:]]) for k in _MEMBERS}
        assert d["A1B2"] == pytest.approx(rb1, abs=1e-14)
        assert d["B1A2"] == pytest.approx(rb2, abs=1e-14)
        for side in ("A1B1", "A1A2", "B1B2", "A2B2"):  # A2B2 = s is the non-trivial closure
            assert d[side] == pytest.approx(s, abs=1e-14)
        assert n["A2"][1] == pytest.approx(n["B2"][1], abs=1e-14)  # top side stays horizontal
        assert d["A3A4"] == pytest.approx(rc1, abs=1e-14)
        assert d["B3B4"] == pytest.approx(rc2, abs=1e-14)
        assert d["A3B4"] == pytest.approx(p.L, abs=1e-14)
        assert d["B3A4"] == pytest.approx(p.L, abs=1e-14)
        assert d["A3B3"] == pytest.approx(a, abs=1e-14)
        assert d["A4B4"] == pytest.approx(a, abs=1e-14)  # non-trivial: Ptolemy, Eq. 2
        c1, c2 = n["A4"] - n["A3"], n["B4"] - n["B3"]
        assert c1[0] * c2[1] - c1[1] * c2[0] == pytest.approx(0.0, abs=1e-14)  # cables parallel


_MEMBERS = (
    "A1B2",
    "B1A2",
    "A1B1",
    "A2B2",
    "A1A2",
    "B1B2",
    "A3A4",
    "B3B4",
    "A3B4",
    "B3A4",
    "A3B3",
    "A4B4",
)


def test_forward_matches_independent_construction(any_params, sample_q, build_pose):
    """forward() (Eqs. 5-7) equals O_m = midpoint A4B4 and phi = atan2(A4->B4) to 1e-12."""
    p = any_params
    qs = sample_q(p, 300)
    ref = np.array([build_pose(q, p) for q in qs])
    single = np.array([forward(q, p) for q in qs])
    assert np.max(np.abs(single - ref)) <= 1e-12
    assert np.max(np.abs(forward(qs, p) - ref)) <= 1e-12


def test_nodes_match_independent_construction(any_params, sample_q, build_nodes):
    """kinematics.nodes() places all 8 nodes and the 4 centres like the construction."""
    p = any_params
    qs = sample_q(p, 100)
    batch = kinematics.nodes(qs, p)
    for i, q in enumerate(qs):
        ref = build_nodes(q, p)
        one = kinematics.nodes(q, p)
        for name in kinematics.Nodes._fields:
            assert np.max(np.abs(getattr(one, name) - ref[name])) <= 1e-12, name
            assert np.max(np.abs(getattr(batch, name)[i] - ref[name])) <= 1e-12, name


def test_eq6_printed_yc_is_equivalent(any_params, sample_q):
    """Eq. 6's printed y_c and the form (rc1+rc2)/2 sqrt(4L^2-(rc1+rc2)^2)/(2a) equal forward's."""
    p = any_params
    L = p.L
    for q in sample_q(p, 300):
        rb1, rb2, rc1, rc2 = q
        s = 0.5 * math.hypot(rb1, rb2)
        a = math.sqrt(L**2 - rc1 * rc2)
        yb = rb1 * rb2 / (2 * s)
        printed = (
            (rc1 + rc2)
            / 2
            * math.sqrt(1 + (rc1 * rc2 - rc1**2) ** 2 / (4 * rc1**2 * (rc1 * rc2 - L**2)))
        )
        plain = (rc1 + rc2) / 2 * math.sqrt(4 * L**2 - (rc1 + rc2) ** 2) / (2 * a)
        yc = forward(q, p)[1] - yb - 2 * p.lp
        assert printed == pytest.approx(yc, abs=1e-13)
        assert plain == pytest.approx(yc, abs=1e-13)


def test_forward_eq6_eq7_closed_forms(any_params, sample_q):
    """x = x_b + x_c and phi = 2 arccos((rc1-rc2)/(2a)) - pi as printed in Eqs. 6-7."""
    p = any_params
    for q in sample_q(p, 100):
        rb1, rb2, rc1, rc2 = q
        s = 0.5 * math.hypot(rb1, rb2)
        a = math.sqrt(p.L**2 - rc1 * rc2)
        x = (rb1**2 - rb2**2) / (4 * s) + (rc1**2 - rc2**2) / (4 * a)
        phi = 2 * math.acos((rc1 - rc2) / (2 * a)) - math.pi
        pose = forward(q, p)
        assert pose[0] == pytest.approx(x, abs=1e-14)
        assert pose[2] == pytest.approx(phi, abs=1e-14)


def test_phi_sign_convention(params, build_nodes):
    """Equal cables give phi = 0; rho_c1 > rho_c2 lifts A4 above B4, so phi < 0 (clockwise)."""
    q0 = np.array([0.3, 0.3, 0.1, 0.1])
    assert forward(q0, params)[2] == pytest.approx(0.0, abs=1e-15)
    assert forward(q0, params)[0] == pytest.approx(0.0, abs=1e-15)  # symmetric pose
    q = np.array([0.3, 0.3, 0.15, 0.05])
    n = build_nodes(q, params)
    assert n["A4"][1] > n["B4"][1]  # the longer cable c1 (left) raises the left end A4
    phi = forward(q, params)[2]
    assert phi < 0
    assert phi == pytest.approx(math.atan2(*(n["B4"] - n["A4"])[::-1]), abs=1e-13)
    # ...and the pose is mirror-symmetric: swapping cables (and bars) flips x and phi.
    qm = np.array([0.3, 0.3, 0.05, 0.15])
    assert forward(qm, params) == pytest.approx(forward(q, params) * [-1, 1, -1], abs=1e-14)


def test_forward_rejects_bad_shapes(params):
    """q must be (4,) or (n, 4)."""
    for bad in (np.zeros(3), np.zeros((2, 5)), np.zeros((1, 2, 4))):
        with pytest.raises(ValueError, match="q must have shape"):
            forward(bad, params)
        with pytest.raises(ValueError, match="q must have shape"):
            jacobian(bad, params)


# --- batches ---------------------------------------------------------------------------------


def test_forward_batch_equals_rows(any_params, sample_q):
    """forward on (n, 4) equals per-row calls and has shape (n, 3)."""
    p = any_params
    qs = sample_q(p, 200)
    batch = forward(qs, p)
    assert batch.shape == (200, 3)
    rows = np.array([forward(q, p) for q in qs])
    np.testing.assert_allclose(batch, rows, rtol=0, atol=1e-15)


def test_jacobian_batch_equals_rows(any_params, sample_q):
    """jacobian on (n, 4) equals per-row calls and has shape (n, 3, 4)."""
    p = any_params
    qs = sample_q(p, 200)
    batch = jacobian(qs, p)
    assert batch.shape == (200, 3, 4)
    rows = np.array([jacobian(q, p) for q in qs])
    np.testing.assert_allclose(batch, rows, rtol=0, atol=1e-13)


# --- Jacobian vs finite differences, and the printed Eqs. 8-10 ------------------------------


def test_jacobian_matches_finite_differences(any_params, sample_q):
    """J (Eqs. 8-12) equals central differences of forward() to 1e-6 of max|J| at 250 configs."""
    p = any_params
    qs = sample_q(p, 250)
    worst = 0.0
    for q in qs:
        J = jacobian(q, p)
        err = np.max(np.abs(J - _fd_jacobian(q, p)))
        worst = max(worst, err / np.max(np.abs(J)))
        assert np.all(J[2, :2] == 0.0)  # the bar cross does not rotate the platform
    assert worst <= 1e-6


def test_jacobian_equals_paper_transcription_with_corrected_e3(any_params, sample_q):
    """kinematics.jacobian is Eqs. 8-10 as printed except for the corrected E3."""
    p = any_params
    for q in sample_q(p, 100):
        np.testing.assert_allclose(
            jacobian(q, p), _paper_jacobian(q, p.L, "corrected"), rtol=1e-12, atol=1e-12
        )


def test_eq8_eq9_rows_1_2_as_printed_agree_with_finite_differences(any_params, sample_q):
    """Printed Eq. 8 (J_b) and the position rows of Eq. 9 (E1, E2) are correct."""
    p = any_params
    for q in sample_q(p, 200):
        Jp = _paper_jacobian(q, p.L, "printed")
        Jfd = _fd_jacobian(q, p)
        scale = np.max(np.abs(Jfd))
        assert np.max(np.abs(Jp[:2] - Jfd[:2])) <= 1e-6 * scale
        assert np.max(np.abs(Jp[2, :2] - Jfd[2, :2])) <= 1e-6 * scale


def test_eq10_e3_as_printed_disagrees_with_finite_differences(any_params, sample_q):
    """Erratum: printed E3 gives a wrong phi row; corrected E3 (1 + rj(ri-rj)/2a^2) agrees."""
    p = any_params
    qs = sample_q(p, 200)
    bad = 0
    for q in qs:
        Jfd = _fd_jacobian(q, p)
        scale = np.max(np.abs(Jfd))
        printed = _paper_jacobian(q, p.L, "printed")[2, 2:]
        corrected = _paper_jacobian(q, p.L, "corrected")[2, 2:]
        assert np.max(np.abs(corrected - Jfd[2, 2:])) <= 1e-6 * scale
        # The printed form is the corrected one with its arguments swapped: E3p(i,j) = E3c(j,i),
        # so the printed phi row is the true one with its two magnitudes exchanged.
        np.testing.assert_allclose(printed, -corrected[::-1], rtol=1e-12)
        # The error is (rc1^2 - rc2^2) / (2 a^3 sin(beta)) on both entries, zero only for equal
        # cables; beyond 1 mm of difference it is > 100x the finite-difference tolerance.
        rc1, rc2 = q[2], q[3]
        a = math.sqrt(p.L**2 - rc1 * rc2)
        sb = math.sqrt(1 - (rc1 - rc2) ** 2 / (4 * a**2))
        gap = (rc1**2 - rc2**2) / (2 * a**3 * sb)
        np.testing.assert_allclose(printed - Jfd[2, 2:], [gap, gap], atol=1e-6 * scale)
        if abs(rc1 - rc2) > 1e-3:
            assert np.min(np.abs(printed - Jfd[2, 2:])) > 100 * 1e-6 * scale
            bad += 1
    assert bad > 100  # the sample really exercised unequal cables


def test_eq10_e3_as_printed_at_reference_configuration(params):
    """q = (300, 300, 150, 50) mm: printed dphi/drho_c = (-4.44, 6.22), true (-6.22, 4.44) rad/m."""
    q = np.array([0.3, 0.3, 0.15, 0.05])
    fd = _fd_jacobian(q, params)[2, 2:]
    printed = _paper_jacobian(q, params.L, "printed")[2, 2:]
    np.testing.assert_allclose(fd, [-6.217618, 4.441156], atol=1e-6)
    np.testing.assert_allclose(printed, [-4.441156, 6.217618], atol=1e-6)
    np.testing.assert_allclose(jacobian(q, params)[2, 2:], fd, atol=1e-8)
    # Equal cables: both forms coincide (the printed error vanishes only there).
    qe = np.array([0.3, 0.3, 0.1, 0.1])
    np.testing.assert_allclose(
        _paper_jacobian(qe, params.L, "printed")[2, 2:], jacobian(qe, params)[2, 2:], rtol=1e-14
    )


# --- readings of Eqs. 11, 13, 14 ------------------------------------------------------------


def test_eq11_needs_joint_velocities(params):
    """Eq. 11 must read xdot = J_b rho_b_dot + J_c rho_c_dot; J q itself is not a velocity."""
    q0 = np.array([0.30, 0.26, 0.10, 0.07])
    qdot = np.array([0.004, -0.003, 0.002, 0.005])  # m/s
    dt = 1e-6
    xdot_fd = (forward(q0 + qdot * dt, params) - forward(q0 - qdot * dt, params)) / (2 * dt)
    J = jacobian(q0, params)
    np.testing.assert_allclose(J @ qdot, xdot_fd, atol=1e-9)
    literal = J[:, :2] @ q0[:2] + J[:, 2:] @ q0[2:]  # Eq. 11 as printed (rho, not rho-dot)
    assert np.max(np.abs(literal - xdot_fd)) > 0.1
    # The literal bar-cross term is a position, not a velocity: x_b, y_b are homogeneous of
    # degree 1 in (rho_b1, rho_b2), so by Euler's theorem J_b rho_b = (x_b, y_b, 0).
    s = 0.5 * math.hypot(q0[0], q0[1])
    xb = (q0[0] ** 2 - q0[1] ** 2) / (4 * s)
    yb = q0[0] * q0[1] / (2 * s)
    np.testing.assert_allclose(J[:, :2] @ q0[:2], [xb, yb, 0.0], atol=1e-15)


def test_eq13_printed_order_is_ill_formed_and_consistent_reading_works(params):
    """P (3x3) J^+ (4x3) cannot be formed; J^+ P (x - x*) gives xdot = P (x - x*)."""
    P = -np.diag([2.0, 2.0, 0.1])
    q = np.array([0.30, 0.26, 0.10, 0.07])
    J = jacobian(q, params)
    Jp = np.linalg.pinv(J)
    assert P.shape == (3, 3) and Jp.shape == (4, 3)
    with pytest.raises(ValueError):
        P @ Jp  # the printed product of Eq. 13
    err = np.array([0.002, -0.001, 0.03])
    qdot = Jp @ P @ err
    np.testing.assert_allclose(J @ qdot, P @ err, atol=1e-15)  # decoupled first-order decay


def test_eq14_consistent_reading_descends_h_without_moving_x(params):
    """-k (I - J^+ J) grad h leaves xdot = 0 and makes dh/dt <= 0 (h is minimised)."""
    p = params
    lo, hi = np.asarray(p.q_min), np.asarray(p.q_max)
    alpha = (lo + hi) / 2

    def grad_h(q):  # Eq. 15 with p1 = p2 = 1
        return 0.25 * 2 * (q - alpha) / (hi - alpha) ** 2

    P = -np.diag([2.0, 2.0, 0.1])
    with pytest.raises(ValueError):
        P @ np.ones(4)  # Eq. 14 as printed applies P to the 4-vector null-space term
    q = np.array([0.30, 0.26, 0.10, 0.07])
    J = jacobian(q, p)
    N = np.eye(4) - np.linalg.pinv(J) @ J
    g = grad_h(q)
    qdot = -1.0 * N @ g
    np.testing.assert_allclose(J @ qdot, 0.0, atol=1e-14 * np.abs(J).max() * np.abs(g).max())
    assert g @ qdot < -1e-3 * (g @ g)  # strictly descending here


# --- springs and admissibility ---------------------------------------------------------------


def test_spring_lengths_match_node_distances(any_params, sample_q, build_nodes):
    """spring_lengths = |A1B1|, |A2B2|, |A1A2|, |B1B2|, |A3B3|, |A4B4| of the construction."""
    p = any_params
    qs = sample_q(p, 100)
    batch = kinematics.spring_lengths(qs, p)
    assert batch.shape == (100, 6)
    pairs = [("A1", "B1"), ("A2", "B2"), ("A1", "A2"), ("B1", "B2"), ("A3", "B3"), ("A4", "B4")]
    for i, q in enumerate(qs):
        n = build_nodes(q, p)
        ref = [math.dist(n[u], n[v]) for u, v in pairs]
        np.testing.assert_allclose(kinematics.spring_lengths(q, p), ref, atol=1e-14)
        np.testing.assert_allclose(batch[i], ref, atol=1e-14)


def test_eq1_eq2_float_and_array_paths_are_bit_equal(any_params, sample_q):
    """bar_cross_side and cable_cross_spring give the same bits on floats (math.sqrt, the
    control tick's path) as on arrays (np.sqrt), and the sides of the construction."""
    p = any_params
    qs = sample_q(p, 200)
    s_arr = kinematics.bar_cross_side(qs[:, 0], qs[:, 1], np.sqrt)
    a_arr = kinematics.cable_cross_spring(qs[:, 2], qs[:, 3], p.L, np.sqrt)
    for q, s, a in zip(qs.tolist(), s_arr.tolist(), a_arr.tolist(), strict=True):
        assert kinematics.bar_cross_side(q[0], q[1]) == s
        assert kinematics.cable_cross_spring(q[2], q[3], p.L) == a
        assert kinematics.cable_cross_spring_squared(q[2], q[3], p.L) == pytest.approx(a * a)
    np.testing.assert_array_equal(
        np.stack(kinematics.cross_sides(qs, p), axis=-1), np.c_[s_arr, a_arr]
    )
    n = kinematics.nodes(qs, p)
    np.testing.assert_allclose(s_arr, np.linalg.norm(n.B1 - n.A1, axis=-1), rtol=1e-14)
    np.testing.assert_allclose(a_arr, np.linalg.norm(n.B4 - n.A4, axis=-1), rtol=1e-14)


def test_eq2_where_the_cable_cross_cannot_close(params):
    """a^2 <= 0 past rho_c1 rho_c2 = L^2: math.sqrt raises, np.sqrt gives NaN."""
    rc = params.L * 1.01
    assert kinematics.cable_cross_spring_squared(rc, rc, params.L) < 0
    with pytest.raises(ValueError):
        kinematics.cable_cross_spring(rc, rc, params.L)
    with np.errstate(invalid="ignore"):
        assert np.isnan(kinematics.cable_cross_spring(np.array([rc]), rc, params.L, np.sqrt)[0])


def test_spring_ranges(any_params):
    """spring_ranges is [l0b, l0b + delta_eb] x4 then [l0c, l0c + delta_ec] x2."""
    p = any_params
    r = kinematics.spring_ranges(p)
    assert r.shape == (6, 2)
    for row in r[:4]:
        assert tuple(row) == (p.l0b, p.l0b + p.delta_eb)
    for row in r[4:]:
        assert tuple(row) == (p.l0c, p.l0c + p.delta_ec)


def test_table1_limits_bar_corner_and_cable_box(params):
    """Table 1: s = 141.4 mm >= l0b at the bar box lower corner; the upper corner overstretches."""
    p = params
    s_corner = kinematics.spring_lengths(np.array([0.2, 0.2, 0.1, 0.1]), p)[0]
    assert s_corner == pytest.approx(0.1 * math.sqrt(2), abs=1e-15)
    assert s_corner >= p.l0b  # the paper: s >= 140 mm sets rho_b >= 200 mm
    # sqrt(2)*l0b = 197.99 mm is the exact lowest equal-bar length with unslackened springs
    b = math.sqrt(2) * p.l0b
    assert kinematics.spring_lengths(np.array([b, b, 0.1, 0.1]), p)[0] == pytest.approx(p.l0b)
    # The box's upper corner overstretches the bar springs: s = 353.6 mm > 280 mm.
    assert not kinematics.is_admissible(np.array([0.5, 0.5, 0.1, 0.1]), p)


def test_box_limits_hold_for_every_parameter_set(any_params):
    """Over the joint box, s >= l0b everywhere and a stays in [l0c, l0c + delta_ec]."""
    p = any_params
    rb = np.linspace(p.rho_b_min, p.rho_b_max, 61)
    rc = np.linspace(p.rho_c_min, p.rho_c_max, 61)
    B1, B2 = np.meshgrid(rb, rb)
    C1, C2 = np.meshgrid(rc, rc)
    q = np.stack([B1.ravel(), B2.ravel(), C1.ravel(), C2.ravel()], axis=-1)
    ell = kinematics.spring_lengths(q, p)
    assert ell[:, 0].min() >= p.l0b
    assert ell[:, 4].min() >= p.l0c
    assert ell[:, 4].max() <= p.l0c + p.delta_ec
    # So in the box only the bar springs' upper bound can exclude a configuration.
    ok = kinematics.is_admissible(q, p)
    np.testing.assert_array_equal(ok, ell[:, 0] <= p.l0b + p.delta_eb)


def test_admissibility_messages(params):
    """admissibility() names each violated joint limit, spring range or closure condition."""
    p = params
    assert kinematics.admissibility(np.array([0.3, 0.3, 0.1, 0.1]), p) == []
    msgs = kinematics.admissibility(np.array([0.15, 0.3, 0.1, 0.18]), p)
    assert "rho_b1 = 150.000 mm outside joint limits [200, 500] mm" in msgs
    assert "rho_c2 = 180.000 mm outside joint limits [20, 170] mm" in msgs
    msgs = kinematics.admissibility(np.array([0.5, 0.5, 0.1, 0.1]), p)
    assert msgs == [
        f"spring {n} = 353.553 mm outside [140, 280] mm"
        for n in ("b_bottom", "b_top", "b_left", "b_right")
    ]
    msgs = kinematics.admissibility(np.array([0.3, 0.3, 0.25, 0.25]), p)
    assert "cable cross cannot close: rho_c1 * rho_c2 >= L^2" in msgs
    msgs = kinematics.admissibility(np.array([0.3, 0.3, 0.19, 0.19]), p)
    assert "spring c_bottom = 62.450 mm outside [100, 200] mm" in msgs
    assert "spring c_top = 62.450 mm outside [100, 200] mm" in msgs
    # tol widens every bound
    q = np.array([0.1999, 0.3, 0.1, 0.1])
    assert kinematics.admissibility(q, p) != []
    assert kinematics.admissibility(q, p, tol=2e-4) == []
    with pytest.raises(ValueError, match="one configuration"):
        kinematics.admissibility(np.zeros((2, 4)), p)


def test_admissibility_cannot_close_by_difference(params):
    """|rho_c1 - rho_c2| >= 2a (equivalently rho_c1 + rho_c2 >= 2L) is reported."""
    q = np.array([0.3, 0.3, 0.30, 0.11])  # rho_c1 rho_c2 = 0.033 < L^2 but sum 0.41 > 2L
    msgs = kinematics.admissibility(q, params)
    assert "cable cross cannot close: |rho_c1 - rho_c2| >= 2 L_A3B3" in msgs
    assert not kinematics.is_admissible(q, params)
    # |rc1 - rc2| < 2a  <=>  (rc1 + rc2)^2 < 4 L^2, so inside the box (rc < L) it always closes.
    q = np.array([0.3, 0.3, 0.17, 0.02])
    a = math.sqrt(params.L**2 - 0.17 * 0.02)
    assert abs(0.17 - 0.02) < 2 * a
    assert kinematics.admissibility(q, params) == []


def test_is_admissible_batch_equals_single(any_params, rng):
    """is_admissible on a batch equals per-row calls and agrees with admissibility() == []."""
    p = any_params
    lo, hi = np.asarray(p.q_min), np.asarray(p.q_max)
    span = hi - lo
    qs = lo - 0.2 * span + 1.4 * span * rng.random((400, 4))
    batch = kinematics.is_admissible(qs, p)
    assert batch.dtype == bool and batch.shape == (400,)
    single = np.array([kinematics.is_admissible(q, p) for q in qs])
    listed = np.array([kinematics.admissibility(q, p) == [] for q in qs])
    np.testing.assert_array_equal(batch, single)
    np.testing.assert_array_equal(batch, listed)
    assert 40 < batch.sum() < 360  # both outcomes are exercised
    assert isinstance(kinematics.is_admissible(qs[0], p), bool)


def test_sampler_is_seeded_and_admissible(params, sample_q):
    """The shared sampler is reproducible and returns only admissible configurations."""
    a, b = sample_q(params, 50, seed=7), sample_q(params, 50, seed=7)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (50, 4)
    assert kinematics.is_admissible(a, params).all()
    assert not np.array_equal(a, sample_q(params, 50, seed=8))


# --- the controllers' world never imports MuJoCo --------------------------------------------


def test_controllers_do_not_import_mujoco():
    """Importing every module of controllers (the model and the laws) leaves mujoco out of
    sys.modules."""
    code = (
        "import importlib, pkgutil, sys, controllers; "
        "[importlib.import_module(m.name) for m in "
        "pkgutil.walk_packages(controllers.__path__, 'controllers.')]; "
        "assert 'controllers.model.dynamics' in sys.modules; "
        "assert 'mujoco' not in sys.modules, 'mujoco imported'"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


def test_no_mujoco_import_in_controllers_sources():
    """No file under controllers/ contains 'import mujoco' or 'from mujoco'."""
    root = pathlib.Path(controllers.__file__).parent
    files = sorted(root.rglob("*.py"))
    assert files
    for f in files:
        text = f.read_text(encoding="utf-8")
        assert "import mujoco" not in text, f
        assert "from mujoco" not in text, f

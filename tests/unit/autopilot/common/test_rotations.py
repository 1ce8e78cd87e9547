"""rotations.py against scipy's Rotation (used as an oracle in tests only) and against the paper's equations.

Conventions (docs/conventions.md, Frames and attitude): q = (w, x, y, z) is the body-to-world rotation, D = R(q)ᵀ
maps world components to body components, Ḋ = −[Ω×] D (paper eq. 1), q̇ = ½ q ⊗ (0, Ω).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from autopilot.common import linalg3 as la
from autopilot.common import rotations as rot

SETTINGS = settings(max_examples=150, deadline=None)
TOL = 1e-12


def m(a) -> np.ndarray:
    return np.array(a, dtype=float).reshape(3, 3)


unit = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False)


@st.composite
def quats(draw) -> tuple[float, float, float, float]:
    q = draw(st.tuples(unit, unit, unit, unit))
    n = math.sqrt(sum(c * c for c in q))
    assume(n > 0.1)
    return tuple(c / n for c in q)


@st.composite
def rotvecs(draw, max_angle: float = math.pi) -> tuple[float, float, float]:
    axis = draw(st.tuples(unit, unit, unit))
    n = math.sqrt(sum(c * c for c in axis))
    assume(n > 0.1)
    angle = draw(st.floats(min_value=0.0, max_value=max_angle))
    return tuple(angle * c / n for c in axis)


angle_pi = st.floats(min_value=-math.pi, max_value=math.pi)


def scipy_rot(q) -> Rotation:
    w, x, y, z = q
    return Rotation.from_quat([x, y, z, w])


def scipy_quat(r: Rotation) -> np.ndarray:
    x, y, z, w = r.as_quat()
    return np.array([w, x, y, z])


def angle_diff(a: float, b: float) -> float:
    """a − b reduced to [−π, π] (independent of rot.wrap_pi, which is under test)."""
    return math.remainder(a - b, 2 * math.pi)


def same_up_to_sign(a, b, tol: float = 1e-12) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return bool(np.allclose(a, b, atol=tol, rtol=0) or np.allclose(a, -b, atol=tol, rtol=0))


# --- skew and quaternion algebra -------------------------------------------------------------------------------


finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)


@SETTINGS
@given(st.tuples(finite, finite, finite), st.tuples(finite, finite, finite))
def test_skew_is_cross_product(v, u) -> None:
    s = rot.skew(v)
    np.testing.assert_allclose(la.mat_vec(s, u), np.cross(v, u), rtol=1e-12, atol=1e-8)
    np.testing.assert_array_equal(m(s), -m(s).T)


def test_quat_mul_hamilton_units() -> None:
    i, j, k = (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0)
    assert rot.quat_mul(i, j) == k
    assert rot.quat_mul(j, k) == i
    assert rot.quat_mul(k, i) == j
    assert rot.quat_mul(j, i) == (0.0, 0.0, 0.0, -1.0)
    assert rot.quat_mul(i, i) == (-1.0, 0.0, 0.0, 0.0)


@SETTINGS
@given(quats(), quats())
def test_quat_mul_is_scipy_composition(p, q) -> None:
    pq = rot.quat_mul(p, q)
    ref = scipy_quat(scipy_rot(p) * scipy_rot(q))
    assert same_up_to_sign(pq, ref)
    # and the matrices compose accordingly: D(p ⊗ q) = D(q) D(p)
    np.testing.assert_allclose(m(rot.dcm_from_quat(pq)), m(rot.dcm_from_quat(q)) @ m(rot.dcm_from_quat(p)), atol=1e-12)


@SETTINGS
@given(quats())
def test_quat_conj_and_normalize(q) -> None:
    prod = rot.quat_mul(q, rot.quat_conj(q))
    np.testing.assert_allclose(prod, [1.0, 0.0, 0.0, 0.0], atol=1e-14)
    big = tuple(7.5 * c for c in q)
    np.testing.assert_allclose(rot.quat_normalize(big), q, atol=1e-15)


def test_quat_normalize_rejects_zero_and_nan() -> None:
    with pytest.raises(ValueError):
        rot.quat_normalize((0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        rot.quat_normalize((math.nan, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        rot.quat_normalize((math.inf, 0.0, 0.0, 0.0))


# --- quaternion ↔ matrix -------------------------------------------------------------------------------------


@SETTINGS
@given(quats())
def test_dcm_from_quat_is_transpose_of_scipy_matrix(q) -> None:
    D = m(rot.dcm_from_quat(q))
    np.testing.assert_allclose(D, scipy_rot(q).as_matrix().T, atol=TOL)
    np.testing.assert_allclose(D @ D.T, np.eye(3), atol=TOL)
    assert np.linalg.det(D) == pytest.approx(1.0, abs=TOL)


@SETTINGS
@given(quats(), st.tuples(finite, finite, finite))
def test_dcm_maps_world_to_body(q, v_body) -> None:
    # v_G = q ⊗ v_B ⊗ q*, and D v_G = v_B
    v_world = rot.quat_mul(rot.quat_mul(q, (0.0, *v_body)), rot.quat_conj(q))
    np.testing.assert_allclose(v_world[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(la.mat_vec(rot.dcm_from_quat(q), v_world[1:]), v_body, rtol=1e-12, atol=1e-9)


@SETTINGS
@given(quats())
@example((0.0, 1.0, 0.0, 0.0))  # 180° rotations: tr D = −1, other Shepperd branches
@example((0.0, 0.0, 1.0, 0.0))
@example((0.0, 0.0, 0.0, 1.0))
@example((0.0, 0.6, 0.8, 0.0))
@example((1e-9, -0.6, 0.0, 0.8))
def test_quat_from_dcm_round_trip(q) -> None:
    D = rot.dcm_from_quat(q)
    q2 = rot.quat_from_dcm(D)
    assert q2[0] >= 0.0
    assert sum(c * c for c in q2) == pytest.approx(1.0, abs=1e-14)
    assert same_up_to_sign(q2, q, tol=1e-12)
    np.testing.assert_allclose(rot.dcm_from_quat(q2), D, atol=1e-12)


# --- rotation vector -----------------------------------------------------------------------------------------


@SETTINGS
@given(rotvecs(max_angle=1.9 * math.pi))
@example((0.0, 0.0, 0.0))
@example((1e-10, -2e-10, 3e-11))
@example((3e-9, 0.0, 0.0))
def test_quat_from_rotvec_matches_scipy(r) -> None:
    q = rot.quat_from_rotvec(r)
    ref = scipy_quat(Rotation.from_rotvec(r))
    assert same_up_to_sign(q, ref, tol=1e-14)
    assert sum(c * c for c in q) == pytest.approx(1.0, abs=1e-14)


@SETTINGS
@given(quats())
def test_rotvec_from_quat_matches_scipy(q) -> None:
    r = rot.rotvec_from_quat(q)
    ref = scipy_rot(q).as_rotvec()
    angle = np.linalg.norm(ref)
    assert np.linalg.norm(r) <= math.pi + 1e-12
    if angle < math.pi - 1e-6:  # away from π, where r and −r are the same rotation
        np.testing.assert_allclose(r, ref, atol=1e-10)
    else:
        np.testing.assert_allclose(Rotation.from_rotvec(r).as_matrix(), scipy_rot(q).as_matrix(), atol=1e-10)


@SETTINGS
@given(rotvecs(max_angle=math.pi - 1e-6))
@example((1e-13, 0.0, -1e-13))
@example((2e-9, 1e-9, 0.0))
def test_rotvec_round_trip(r) -> None:
    np.testing.assert_allclose(rot.rotvec_from_quat(rot.quat_from_rotvec(r)), r, rtol=1e-9, atol=1e-15)


# --- rotation angle ------------------------------------------------------------------------------------------


@SETTINGS
@given(quats())
def test_rotation_angle_is_scipy_magnitude(q) -> None:
    angle = rot.rotation_angle(rot.dcm_from_quat(q))
    assert 0.0 <= angle <= math.pi
    assert angle == pytest.approx(scipy_rot(q).magnitude(), abs=1e-9)


# --- Gibbs vector, paper eqs (9)–(11) -----------------------------------------------------------------------


def gibbs_eq10(g) -> np.ndarray:
    g = np.asarray(g, float)
    gg = g @ g
    return ((1 - gg) * np.eye(3) + 2 * np.outer(g, g) - 2 * m(rot.skew(tuple(g)))) / (1 + gg)


def gibbs_eq11(D) -> np.ndarray:
    D = m(D)
    return np.array([D[1, 2] - D[2, 1], D[2, 0] - D[0, 2], D[0, 1] - D[1, 0]]) / (1 + np.trace(D))


@SETTINGS
@given(rotvecs(max_angle=math.pi - 1e-3))
def test_gibbs_is_axis_times_tan_half_angle(r) -> None:
    """g̃ = ε tan(ϑ/2), eq. (9), with (ε, ϑ) the axis and angle of the body-to-world rotation of D."""
    q = rot.quat_from_rotvec(r)
    D = rot.dcm_from_quat(q)
    rv = scipy_rot(q).as_rotvec()
    angle = np.linalg.norm(rv)
    expected = np.zeros(3) if angle == 0 else rv / angle * math.tan(angle / 2)
    g = rot.gibbs_from_dcm(D)
    # 1 + tr D ≈ 4 / (1 + |g|²): relative rounding error grows like |g|² ε near ϑ = π
    rtol = 1e-12 + 1e-13 * float(expected @ expected)
    np.testing.assert_allclose(g, expected, rtol=rtol, atol=1e-12)
    np.testing.assert_allclose(g, gibbs_eq11(D), rtol=rtol, atol=1e-15)


@SETTINGS
@given(st.tuples(*([st.floats(min_value=-50.0, max_value=50.0)] * 3)))
def test_gibbs_eq10_eq11_round_trip(g) -> None:
    D = rot.dcm_from_gibbs(g)
    np.testing.assert_allclose(m(D), gibbs_eq10(g), atol=1e-13)
    np.testing.assert_allclose(m(D) @ m(D).T, np.eye(3), atol=1e-12)
    assert np.linalg.det(m(D)) == pytest.approx(1.0, abs=1e-12)
    # eq (11) inverts eq (10); the conditioning of 1 + tr D worsens like (1 + |g|²)
    np.testing.assert_allclose(rot.gibbs_from_dcm(D), g, rtol=1e-9 * (1 + np.dot(g, g)), atol=1e-12)


@SETTINGS
@given(quats())
def test_gibbs_from_dcm_round_trip_through_eq10(q) -> None:
    D = rot.dcm_from_quat(q)
    assume(1.0 + la.trace(D) > 1e-3)
    np.testing.assert_allclose(rot.dcm_from_gibbs(rot.gibbs_from_dcm(D)), D, atol=1e-9)


def test_gibbs_min_denominator_keeps_it_finite_at_pi() -> None:
    D = (-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0)  # 180° about z
    g = rot.gibbs_from_dcm(D, min_denominator=1e-9)
    assert all(math.isfinite(c) for c in g)
    # just below 180° the vector is huge but finite, with its direction kept
    for gap in (1e-3, 1e-6, 1e-9):
        Dn = rot.dcm_from_quat(rot.quat_from_rotvec((0.0, 0.0, math.pi - gap)))
        gn = rot.gibbs_from_dcm(Dn, min_denominator=1e-9)
        assert all(math.isfinite(c) for c in gn)
        assert 0.0 < gn[2] <= 2.0 / 1e-9 and abs(gn[0]) < 1e-6 and abs(gn[1]) < 1e-6
        if gap == 1e-3:  # denominator 1 + tr D ≈ gap² ≫ 1e-9: not clamped, exact eq (11)
            assert gn[2] == pytest.approx(math.tan((math.pi - gap) / 2), rel=1e-6)


# --- Euler angles --------------------------------------------------------------------------------------------


half_pi_open = st.floats(min_value=-math.pi / 2 + 1e-4, max_value=math.pi / 2 - 1e-4)


@SETTINGS
@given(angle_pi, angle_pi, angle_pi)
def test_elementary_rotations_are_passive(a, b, c) -> None:
    # Rk(a) = R_scipy(axis k, a)ᵀ: the passive matrix of an active rotation about body axis k
    for f, axis in ((rot.r1, "x"), (rot.r2, "y"), (rot.r3, "z")):
        np.testing.assert_allclose(m(f(a)), Rotation.from_euler(axis, a).as_matrix().T, atol=TOL)


@SETTINGS
@given(angle_pi, half_pi_open, angle_pi)
def test_euler123_products_and_round_trip(phi, theta, psi) -> None:
    D = rot.dcm_from_euler123(phi, theta, psi)
    product = la.mat_mul(la.mat_mul(rot.r3(psi), rot.r2(theta)), rot.r1(phi))
    np.testing.assert_allclose(D, product, atol=TOL)
    phi2, theta2, psi2 = rot.euler123_from_dcm(D)
    assert theta2 == pytest.approx(theta, abs=1e-9)
    assert angle_diff(phi2, phi) == pytest.approx(0.0, abs=1e-9)
    assert angle_diff(psi2, psi) == pytest.approx(0.0, abs=1e-9)


@SETTINGS
@given(quats())
def test_euler123_from_dcm_reconstructs_any_attitude(q) -> None:
    D = rot.dcm_from_quat(q)
    assume(abs(D[6]) < 1 - 1e-6)  # away from gimbal lock
    np.testing.assert_allclose(rot.dcm_from_euler123(*rot.euler123_from_dcm(D)), D, atol=1e-9)


def test_euler123_thrust_direction_independent_of_heading() -> None:
    """docs/vehicle-model.md §3: with this sequence D̄ᵀ e3 does not depend on ψ̄."""
    for psi in np.linspace(-3, 3, 7):
        n = la.mat_t_vec(rot.dcm_from_euler123(0.2, -0.3, psi), (0.0, 0.0, 1.0))
        np.testing.assert_allclose(n, la.mat_t_vec(rot.dcm_from_euler123(0.2, -0.3, 0.0), (0.0, 0.0, 1.0)), atol=1e-15)


@SETTINGS
@given(angle_pi, half_pi_open, angle_pi)
def test_euler_zyx_products_round_trip_and_scipy(roll, pitch, yaw) -> None:
    D = rot.dcm_from_euler_zyx(roll, pitch, yaw)
    product = la.mat_mul(la.mat_mul(rot.r1(roll), rot.r2(pitch)), rot.r3(yaw))
    np.testing.assert_allclose(D, product, atol=TOL)
    # scipy 'ZYX' (intrinsic yaw, pitch, roll) gives the body-to-world matrix R = Dᵀ
    np.testing.assert_allclose(m(D), Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix().T, atol=TOL)
    r2, p2, y2 = rot.euler_zyx_from_dcm(D)
    assert p2 == pytest.approx(pitch, abs=1e-9)
    assert angle_diff(r2, roll) == pytest.approx(0.0, abs=1e-9)
    assert angle_diff(y2, yaw) == pytest.approx(0.0, abs=1e-9)
    # the quaternion versions
    q = rot.quat_from_euler_zyx(roll, pitch, yaw)
    assert same_up_to_sign(q, scipy_quat(Rotation.from_euler("ZYX", [yaw, pitch, roll])), tol=1e-12)
    np.testing.assert_allclose(rot.dcm_from_quat(q), D, atol=TOL)
    for ours, ref in zip(rot.euler_zyx_from_quat(q), (r2, p2, y2)):
        assert angle_diff(ours, ref) == pytest.approx(0.0, abs=1e-9)
    assert angle_diff(rot.yaw_from_quat(q), yaw) == pytest.approx(0.0, abs=1e-9)


@SETTINGS
@given(quats())
def test_euler_zyx_from_dcm_vs_scipy(q) -> None:
    D = rot.dcm_from_quat(q)
    assume(abs(D[2]) < 1 - 1e-6)
    yaw, pitch, roll = scipy_rot(q).as_euler("ZYX")
    for ours, ref in zip(rot.euler_zyx_from_dcm(D), (roll, pitch, yaw)):
        assert angle_diff(ours, ref) == pytest.approx(0.0, abs=1e-8)  # equal modulo 2π


@SETTINGS
@given(quats())
def test_tilt_angle(q) -> None:
    D = rot.dcm_from_quat(q)
    body_z_in_world = scipy_rot(q).apply([0.0, 0.0, 1.0])
    expected = math.acos(max(-1.0, min(1.0, body_z_in_world[2])))
    assert rot.tilt_angle(D) == pytest.approx(expected, abs=1e-7)


# --- wrap_pi -------------------------------------------------------------------------------------------------


@SETTINGS
@given(st.floats(min_value=-1e6, max_value=1e6))
@example(math.pi)
@example(-math.pi)
@example(3 * math.pi)
@example(0.0)
def test_wrap_pi_range_and_equivalence(a) -> None:
    w = rot.wrap_pi(a)
    assert -math.pi <= w <= math.pi
    # same angle modulo 2π (to the precision |a| allows)
    k = (a - w) / (2 * math.pi)
    assert k == pytest.approx(round(k), abs=1e-9 * (1 + abs(a)))
    if -math.pi <= a < math.pi:
        assert w == pytest.approx(a, abs=1e-15)


def test_wrap_pi_pi_maps_to_minus_pi() -> None:
    assert rot.wrap_pi(math.pi) == -math.pi
    assert rot.wrap_pi(-math.pi) == -math.pi


def test_wrap_pi_half_open_just_below_minus_pi() -> None:
    # (a + π) % 2π rounds up to exactly 2π here; wrap_pi must still return a value in [−π, π)
    a = math.nextafter(-math.pi, -math.inf)
    assert -math.pi <= rot.wrap_pi(a) < math.pi


# --- kinematics, paper eq (1) --------------------------------------------------------------------------------


def _qdot(q, w):
    return tuple(0.5 * c for c in rot.quat_mul(q, (0.0, *w)))


def _rk4_quat(q, w, h):
    def add(a, b, k):
        return tuple(x + k * y for x, y in zip(a, b))

    k1 = _qdot(q, w)
    k2 = _qdot(add(q, k1, h / 2), w)
    k3 = _qdot(add(q, k2, h / 2), w)
    k4 = _qdot(add(q, k3, h), w)
    return tuple(q[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(4))


@SETTINGS
@given(quats(), st.tuples(*([st.floats(min_value=-10.0, max_value=10.0)] * 3)))
def test_quaternion_kinematics_give_paper_eq1(q, w) -> None:
    """D(t) from q̇ = ½ q ⊗ (0, Ω) satisfies Ḋ = −[Ω×] D (eq. 1)."""
    h = 1e-5
    Dp = m(rot.dcm_from_quat(_rk4_quat(q, w, h)))
    Dm = m(rot.dcm_from_quat(_rk4_quat(q, w, -h)))
    Ddot = (Dp - Dm) / (2 * h)
    expected = -m(rot.skew(w)) @ m(rot.dcm_from_quat(q))
    np.testing.assert_allclose(Ddot, expected, atol=1e-7 * (1 + np.linalg.norm(w)) ** 3)
    # and the exact solution of that ODE for constant Ω is q(t) = q(0) ⊗ exp(Ω t)
    np.testing.assert_allclose(
        rot.quat_mul(q, rot.quat_from_rotvec(tuple(h * c for c in w))), _rk4_quat(q, w, h), atol=1e-14
    )

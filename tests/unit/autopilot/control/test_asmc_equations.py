"""Numerical checks of the seed paper's equations (5)–(25) as asmc.py implements them.

Random states from a fixed-seed numpy RNG; derivatives by central finite differences along trajectories that are
integrated independently of the module under test (numpy, one RK4 step of ±h, whose local error O(h⁵) is far below
the O(h²) of the central difference).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from autopilot.common import rotations as rot
from autopilot.control import asmc

N_CASES = 50
H = 1e-5  # finite-difference step, s
J = (0.015, 0.015, 0.02)  # paper's inertia, kg m²
JM = np.diag(J)
JINV = np.linalg.inv(JM)
C = (2.0, 2.0, 2.0)


def t(a: np.ndarray) -> tuple:
    return tuple(float(x) for x in np.asarray(a).ravel())


def m(a) -> np.ndarray:
    return np.array(a, dtype=float).reshape(3, 3)


def sk(v) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def random_dcm(rng: np.random.Generator) -> np.ndarray:
    return Rotation.random(random_state=rng).as_matrix().T


def random_error_pair(rng: np.random.Generator, max_angle: float = math.radians(150)):
    """D and D̄ whose error D̃ = D̄ Dᵀ has an angle below max_angle (so the Gibbs vector stays moderate)."""
    D = random_dcm(rng)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(0.0, max_angle)
    D_tilde = Rotation.from_rotvec(angle * axis).as_matrix().T
    return D_tilde @ D, D


def rk4(f, t0: float, y0: np.ndarray, h: float) -> np.ndarray:
    k1 = f(t0, y0)
    k2 = f(t0 + h / 2, y0 + h / 2 * k1)
    k3 = f(t0 + h / 2, y0 + h / 2 * k2)
    k4 = f(t0 + h, y0 + h * k3)
    return y0 + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def rel_close(actual, expected, rtol: float = 1e-6, scale: float | None = None) -> None:
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    s = max(1.0, float(np.max(np.abs(expected)))) if scale is None else scale
    err = float(np.max(np.abs(actual - expected)))
    assert err <= rtol * s, f"error {err:.3e} > {rtol:.1e} × {s:.3e}\nactual   {actual}\nexpected {expected}"


# --- the closed-loop-free plant of eqs (1), (4) and a command with Ω̄(t) = a + b t -------------------------------


class Trajectory:
    """D, Ω by eqs (1) and (4) under a constant torque; D̄ by Ḋ̄ = −[Ω̄(t)×] D̄ with Ω̄(t) = a + b t."""

    def __init__(self, D_bar0, D0, Omega0, a, b, torque):
        self.y0 = np.concatenate([np.ravel(D0), Omega0, np.ravel(D_bar0)])
        self.a, self.b, self.torque = np.asarray(a, float), np.asarray(b, float), np.asarray(torque, float)

    def omega_bar(self, time: float) -> np.ndarray:
        return self.a + self.b * time

    def rhs(self, time: float, y: np.ndarray) -> np.ndarray:
        D, Om, Db = y[:9].reshape(3, 3), y[9:12], y[12:].reshape(3, 3)
        dD = -sk(Om) @ D
        dOm = JINV @ (-np.cross(Om, JM @ Om) + self.torque)
        dDb = -sk(self.omega_bar(time)) @ Db
        return np.concatenate([dD.ravel(), dOm, dDb.ravel()])

    def at(self, time: float):
        """(D̄, D, Ω, Ω̄) at t = time (0 or ±H)."""
        y = self.y0 if time == 0 else rk4(self.rhs, 0.0, self.y0, time)
        return y[12:].reshape(3, 3), y[:9].reshape(3, 3), y[9:12], self.omega_bar(time)

    def errors(self, time: float):
        """(D̃, Ω̃, g̃, s) by the module's eqs (6), (7), (11), (16)."""
        Db, D, Om, Omb = self.at(time)
        Dt = asmc.attitude_error(t(Db), t(D))
        w = asmc.rate_error(Dt, t(Omb), t(Om))
        g = asmc.gibbs(Dt)
        s = asmc.sliding_variable(C, g, asmc.f1(g, w))
        return np.array(Dt).reshape(3, 3), np.array(w), np.array(g), np.array(s)

    def derivative(self, index: int) -> np.ndarray:
        plus, minus = self.errors(H)[index], self.errors(-H)[index]
        return (plus - minus) / (2 * H)


def random_trajectory(rng: np.random.Generator, torque=None, disturbance=None):
    D_bar, D = random_error_pair(rng)
    Omega = rng.normal(scale=1.0, size=3)
    a = rng.normal(scale=1.0, size=3)
    b = rng.normal(scale=2.0, size=3)
    u = rng.normal(scale=0.2, size=3) if torque is None else np.asarray(torque)
    d = np.zeros(3) if disturbance is None else np.asarray(disturbance)
    return Trajectory(D_bar, D, Omega, a, b, u + d), (D_bar, D, Omega, a, b, u, d)


def paper_terms(D_tilde, w, Omega_bar, dOmega_bar):
    """f1, ∂f1/∂x1, ∂f1/∂x2, f2, B of the module at one state (numpy arrays)."""
    Dt = t(D_tilde)
    g = asmc.gibbs(Dt)
    f1 = np.array(asmc.f1(g, t(w)))
    A = m(asmc.jacobian_f1_x1(g, t(w)))
    M = m(asmc.jacobian_f1_x2(g))
    f2 = np.array(asmc.f2(Dt, J, t(Omega_bar), t(dOmega_bar), t(w)))
    B = m(asmc.input_matrix(Dt, J))
    return np.array(g), f1, A, M, f2, B


# --- eqs (6)–(8): error kinematics ---------------------------------------------------------------------------


def test_eq6_eq7_definitions() -> None:
    rng = np.random.default_rng(6)
    for _ in range(N_CASES):
        D_bar, D = random_dcm(rng), random_dcm(rng)
        Om, Omb = rng.normal(size=3), rng.normal(size=3)
        Dt = m(asmc.attitude_error(t(D_bar), t(D)))
        np.testing.assert_allclose(Dt, D_bar @ D.T, atol=1e-14)
        np.testing.assert_allclose(asmc.rate_error(t(Dt), t(Omb), t(Om)), Omb - Dt @ Om, atol=1e-14)


def test_eq8_error_kinematics() -> None:
    """D̃(t) = D̄(t) D(t)ᵀ with Ḋ = −[Ω×]D and Ḋ̄ = −[Ω̄×]D̄ obeys dD̃/dt = −[Ω̃×]D̃ with Ω̃ of eq (7)."""
    rng = np.random.default_rng(8)
    for _ in range(N_CASES):
        D_bar0, D0 = random_dcm(rng), random_dcm(rng)
        Om, Omb = rng.normal(scale=2.0, size=3), rng.normal(scale=2.0, size=3)

        def D_tilde(time: float) -> np.ndarray:
            Db = expm(-sk(Omb) * time) @ D_bar0
            D = expm(-sk(Om) * time) @ D0
            return m(asmc.attitude_error(t(Db), t(D)))

        fd = (D_tilde(H) - D_tilde(-H)) / (2 * H)
        Dt0 = D_tilde(0.0)
        w = np.array(asmc.rate_error(t(Dt0), t(Omb), t(Om)))
        rel_close(fd, -sk(w) @ Dt0, scale=max(1.0, np.linalg.norm(w)))


# --- eqs (10)/(11): Gibbs vector -----------------------------------------------------------------------------


def test_eq10_eq11_consistency() -> None:
    rng = np.random.default_rng(10)
    for _ in range(N_CASES):
        D_bar, D = random_error_pair(rng, max_angle=math.radians(170))
        Dt = D_bar @ D.T
        g = np.array(asmc.gibbs(t(Dt)))
        gg = g @ g
        eq10 = ((1 - gg) * np.eye(3) + 2 * np.outer(g, g) - 2 * sk(g)) / (1 + gg)
        np.testing.assert_allclose(eq10, Dt, atol=1e-10)
        np.testing.assert_allclose(rot.dcm_from_gibbs(t(g)), t(Dt), atol=1e-10)
        eq11 = np.array([Dt[1, 2] - Dt[2, 1], Dt[2, 0] - Dt[0, 2], Dt[0, 1] - Dt[1, 0]]) / (1 + np.trace(Dt))
        np.testing.assert_allclose(g, eq11, rtol=1e-12, atol=1e-15)
        # eq (9): g̃ = ε tan(ϑ/2) with ε, ϑ the axis and angle of D̃ᵀ (the rotation B → B̄ as an active map)
        rv = Rotation.from_matrix(Dt.T).as_rotvec()
        angle = np.linalg.norm(rv)
        np.testing.assert_allclose(g, rv / angle * math.tan(angle / 2), rtol=1e-9)


def test_gibbs_finite_at_exactly_180_degrees() -> None:
    g = asmc.gibbs((-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0))
    assert all(math.isfinite(c) for c in g)
    # the full step stays finite there too (pure paper law, no large-error mode)
    p = asmc.AsmcParams.paper()
    out, st = asmc.step(
        p,
        J,
        asmc.initial_state(p),
        (-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0),
        (0.0, 0.0, 0.0),
        rot.dcm_from_quat(rot.QUAT_IDENTITY),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        0.01,
    )
    assert all(math.isfinite(c) for c in out.torque + out.s + out.gibbs + st.Ka)
    assert out.error_angle == pytest.approx(math.pi)
    # and near 180° about an arbitrary axis
    rng = np.random.default_rng(180)
    for _ in range(N_CASES):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        Dt = Rotation.from_rotvec((math.pi - rng.uniform(0, 1e-8)) * axis).as_matrix().T
        g = asmc.gibbs(t(Dt))
        assert all(math.isfinite(c) for c in g)
        assert np.linalg.norm(g) <= 2.0 / asmc.GIBBS_MIN_DENOMINATOR * 1.001


# --- eq (12): Gibbs kinematics -------------------------------------------------------------------------------


def test_eq12_gibbs_kinematics() -> None:
    rng = np.random.default_rng(12)
    for _ in range(N_CASES):
        D_bar0, D0 = random_error_pair(rng)
        Om, Omb = rng.normal(scale=2.0, size=3), rng.normal(scale=2.0, size=3)

        def gibbs_at(time: float) -> np.ndarray:
            Db = expm(-sk(Omb) * time) @ D_bar0
            D = expm(-sk(Om) * time) @ D0
            return np.array(asmc.gibbs(asmc.attitude_error(t(Db), t(D))))

        fd = (gibbs_at(H) - gibbs_at(-H)) / (2 * H)
        Dt = asmc.attitude_error(t(D_bar0), t(D0))
        w = asmc.rate_error(Dt, t(Omb), t(Om))
        g = asmc.gibbs(Dt)
        f1 = np.array(asmc.f1(g, w))
        np.testing.assert_allclose(f1, m(asmc.kinematics_matrix(g)) @ np.array(w), rtol=1e-12, atol=1e-12)
        gv = np.array(g)
        np.testing.assert_allclose(
            f1, 0.5 * (np.outer(gv, gv) + sk(gv) + np.eye(3)) @ np.array(w), rtol=1e-12, atol=1e-12
        )
        rel_close(fd, f1)


# --- eq (13): error dynamics ---------------------------------------------------------------------------------


@pytest.mark.parametrize("with_disturbance", [False, True])
def test_eq13_error_dynamics(with_disturbance: bool) -> None:
    """dΩ̃/dt along eqs (1), (4) with Ω̄(t) = a + b t equals f2 + B u + B d (eq 15)."""
    rng = np.random.default_rng(13)
    for _ in range(N_CASES):
        d = rng.normal(scale=0.05, size=3) if with_disturbance else np.zeros(3)
        traj, (D_bar, D, Omega, a, b, u, d) = random_trajectory(rng, disturbance=d)
        fd = traj.derivative(1)
        Dt, w, _, _ = traj.errors(0.0)
        _, _, _, _, f2, B = paper_terms(Dt, w, a, b)
        np.testing.assert_allclose(B, -Dt @ JINV, atol=1e-12)
        expected = f2 + B @ u + B @ d
        rel_close(fd, expected)
        # the paper's written form of eq (13)
        Oc = Dt.T @ (a - w)
        eq13 = Dt @ JINV @ sk(Oc) @ JM @ Oc + sk(w) @ a + b - Dt @ JINV @ (u + d)
        np.testing.assert_allclose(expected, eq13, rtol=1e-10, atol=1e-10)


def test_body_rate_recovers_omega() -> None:
    """Ω̌ = D̃ᵀ(Ω̄ − Ω̃) = Ω (definition under eq 15)."""
    rng = np.random.default_rng(15)
    for _ in range(N_CASES):
        D_bar, D = random_dcm(rng), random_dcm(rng)
        Om, Omb = rng.normal(scale=3.0, size=3), rng.normal(scale=3.0, size=3)
        Dt = asmc.attitude_error(t(D_bar), t(D))
        w = asmc.rate_error(Dt, t(Omb), t(Om))
        np.testing.assert_allclose(asmc.body_rate(Dt, t(Omb), w), Om, atol=1e-12)


# --- Jacobians of f1 -----------------------------------------------------------------------------------------


def test_jacobians_of_f1() -> None:
    rng = np.random.default_rng(16)
    h = 1e-6
    for _ in range(N_CASES):
        g = rng.normal(scale=1.5, size=3)
        w = rng.normal(scale=2.0, size=3)
        A = m(asmc.jacobian_f1_x1(t(g), t(w)))
        M = m(asmc.jacobian_f1_x2(t(g)))
        A_fd = np.empty((3, 3))
        M_fd = np.empty((3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            A_fd[:, j] = (np.array(asmc.f1(t(g + e), t(w))) - np.array(asmc.f1(t(g - e), t(w)))) / (2 * h)
            M_fd[:, j] = (np.array(asmc.f1(t(g), t(w + e))) - np.array(asmc.f1(t(g), t(w - e)))) / (2 * h)
        rel_close(A, A_fd)
        rel_close(M, M_fd)
        np.testing.assert_allclose(A, 0.5 * ((g @ w) * np.eye(3) + np.outer(g, w) - sk(w)), atol=1e-12)


# --- eq (17): sliding-variable dynamics ----------------------------------------------------------------------


@pytest.mark.parametrize("with_disturbance", [False, True])
def test_eq17_sliding_variable_dynamics(with_disturbance: bool) -> None:
    rng = np.random.default_rng(17)
    for _ in range(N_CASES):
        d = rng.normal(scale=0.05, size=3) if with_disturbance else np.zeros(3)
        traj, (D_bar, D, Omega, a, b, u, d) = random_trajectory(rng, disturbance=d)
        fd = traj.derivative(3)
        Dt, w, g, s = traj.errors(0.0)
        np.testing.assert_allclose(s, np.array(C) * g + np.array(asmc.f1(t(g), t(w))), atol=1e-14)
        _, f1, A, M, f2, B = paper_terms(Dt, w, a, b)
        eq17 = np.diag(C) @ f1 + A @ f1 + M @ f2 + M @ B @ u + M @ B @ d
        rel_close(fd, eq17)


# --- eqs (23)/(24): the control law --------------------------------------------------------------------------


def _law_inputs(rng: np.random.Generator):
    D_bar, D = random_error_pair(rng)
    Om, Omb, dOmb = rng.normal(size=3), rng.normal(size=3), rng.normal(scale=2.0, size=3)
    Ka = rng.uniform(0.05, 2.0, size=3)
    Dt = m(asmc.attitude_error(t(D_bar), t(D)))
    w = np.array(asmc.rate_error(t(Dt), t(Omb), t(Om)))
    g, f1, A, M, f2, B = paper_terms(Dt, w, Omb, dOmb)
    s = np.array(asmc.sliding_variable(C, t(g), t(f1)))
    sw = np.array(asmc.switching_term(asmc.AsmcParams.paper(), t(s)))
    u = np.array(asmc.control_law(t(Dt), J, C, t(Ka), t(g), t(w), t(f1), t(f2), t(sw)))
    return D_bar, D, Om, Omb, dOmb, Ka, Dt, w, g, f1, A, M, f2, B, s, sw, u


def test_control_law_equals_generic_eq24() -> None:
    rng = np.random.default_rng(24)
    for _ in range(N_CASES):
        *_, Ka, Dt, w, g, f1, A, M, f2, B, s, sw, u = _law_inputs(rng)
        np.testing.assert_array_equal(sw, np.sign(s))
        generic = -np.linalg.inv(M @ B) @ (np.diag(C) @ f1 + A @ f1 + M @ f2 + np.diag(Ka) @ np.sign(s))
        rel_close(u, generic, rtol=1e-10)


def test_eq23_closed_loop_sliding_dynamics() -> None:
    """With u of eq (24), eq (17) gives ṡ = −Ka sign(s) + ∂f1/∂x2 B d (eq 23)."""
    rng = np.random.default_rng(23)
    for _ in range(N_CASES):
        *_, Ka, Dt, w, g, f1, A, M, f2, B, s, sw, u = _law_inputs(rng)
        for d in (np.zeros(3), rng.normal(scale=0.05, size=3)):
            sdot = np.diag(C) @ f1 + A @ f1 + M @ f2 + M @ B @ u + M @ B @ d
            expected = -Ka * np.sign(s) + M @ B @ d
            scale = 1.0 + np.max(np.abs(M @ B @ u))  # the terms that cancel
            np.testing.assert_allclose(sdot, expected, rtol=0, atol=1e-9 * scale)


def test_eq23_along_a_trajectory() -> None:
    """End to end: apply u + d to the rigid body and difference s(t) numerically."""
    rng = np.random.default_rng(230)
    for _ in range(N_CASES):
        D_bar, D, Om, Omb, dOmb, Ka, Dt, w, g, f1, A, M, f2, B, s, sw, u = _law_inputs(rng)
        d = rng.normal(scale=0.05, size=3)
        traj = Trajectory(D_bar, D, Om, Omb, dOmb, u + d)
        fd = traj.derivative(3)
        rel_close(fd, -Ka * np.sign(s) + M @ B @ d, scale=max(1.0, np.max(np.abs(M @ B @ u))))


def test_step_composes_the_paper_law() -> None:
    """asmc.step with the paper's parameters is eqs (6), (7), (11), (16), (24), (25) in sequence."""
    rng = np.random.default_rng(2425)
    p = asmc.AsmcParams.paper()
    for _ in range(N_CASES):
        D_bar, D, Om, Omb, dOmb, Ka, Dt, w, g, f1, A, M, f2, B, s, sw, u = _law_inputs(rng)
        st = asmc.AsmcState(t(Ka))
        out, st2 = asmc.step(p, J, st, t(D), t(Om), t(D_bar), t(Omb), t(dOmb), 0.01)
        np.testing.assert_allclose(out.torque, u, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out.s, s, atol=1e-14)
        np.testing.assert_allclose(out.gibbs, g, atol=1e-14)
        assert out.large_error is False
        assert out.error_angle == pytest.approx(rot.rotation_angle(t(Dt)), abs=1e-12)
        np.testing.assert_allclose(st2.Ka, Ka + np.array(p.Gamma) * np.abs(s) * 0.01, rtol=1e-14)
        _, st3 = asmc.step(p, J, st, t(D), t(Om), t(D_bar), t(Omb), t(dOmb), 0.01, adapt_gain=False)
        assert st3.Ka == st.Ka


# --- eq (25) and the switching term --------------------------------------------------------------------------


def test_adapt_eq25_euler_step() -> None:
    rng = np.random.default_rng(25)
    p = asmc.AsmcParams.paper()
    assert p.ka_max == math.inf and p.adaptation == "pure"
    for _ in range(N_CASES):
        Ka = rng.uniform(0.1, 5.0, size=3)
        s = rng.normal(scale=3.0, size=3)
        dt = rng.uniform(1e-4, 0.1)
        out = asmc.adapt(p, t(Ka), t(s), dt)
        np.testing.assert_allclose(out, Ka + np.array(p.Gamma) * np.abs(s) * dt, rtol=1e-15)
        assert all(o >= k for o, k in zip(out, Ka))  # non-decreasing (Lemma 4)
    # per-axis Γ
    q = asmc.AsmcParams(Gamma=(0.0, 0.5, 2.0), ka_max=math.inf)
    assert asmc.adapt(q, (1.0, 1.0, 1.0), (-2.0, -2.0, 0.5), 0.1) == pytest.approx((1.0, 1.1, 1.1))


def test_adapt_cap() -> None:
    p = asmc.AsmcParams(ka_max=0.5, Gamma=(1.0, 1.0, 1.0))
    out = asmc.adapt(p, (0.1, 0.45, 0.5), (10.0, 0.2, -3.0), 0.1)
    assert out == pytest.approx((0.5, 0.47, 0.5))
    assert max(out) <= 0.5


def test_adapt_dead_zone() -> None:
    p = asmc.AsmcParams(adaptation="dead_zone", boundary_layer=0.05, Gamma=(1.0, 1.0, 1.0), ka_max=math.inf)
    out = asmc.adapt(p, (0.1, 0.1, 0.1), (0.049, -0.049, 0.2), 0.1)
    assert out == pytest.approx((0.1, 0.1, 0.12))
    out = asmc.adapt(p, (0.1, 0.1, 0.1), (-0.06, 0.0, 0.05), 0.1)
    assert out == pytest.approx((0.106, 0.1, 0.105))
    # the pure law grows inside the layer
    pure = asmc.AsmcParams(boundary_layer=0.05, Gamma=(1.0, 1.0, 1.0), ka_max=math.inf)
    assert asmc.adapt(pure, (0.1, 0.1, 0.1), (0.049, -0.049, 0.0), 0.1) == pytest.approx((0.1049, 0.1049, 0.1))


def test_switching_term_sign() -> None:
    p = asmc.AsmcParams.paper()
    assert asmc.switching_term(p, (0.3, -1e-12, 0.0)) == (1.0, -1.0, 0.0)
    assert asmc.switching_term(p, (-5.0, 2e-300, -0.0)) == (-1.0, 1.0, 0.0)


def test_switching_term_boundary_layer() -> None:
    p = asmc.AsmcParams(switching="boundary_layer", boundary_layer=0.1)
    assert asmc.switching_term(p, (0.05, -0.02, 0.0)) == pytest.approx((0.5, -0.2, 0.0))
    assert asmc.switching_term(p, (0.1, -0.1, 7.0)) == pytest.approx((1.0, -1.0, 1.0))
    assert asmc.switching_term(p, (-3.0, 0.0999, -0.25)) == pytest.approx((-1.0, 0.999, -1.0))
    rng = np.random.default_rng(26)
    for _ in range(N_CASES):
        s = rng.normal(scale=0.2, size=3)
        np.testing.assert_allclose(asmc.switching_term(p, t(s)), np.clip(s / 0.1, -1, 1), rtol=1e-15)


def test_params_validation() -> None:
    with pytest.raises(ValueError):
        asmc.AsmcParams(switching="tanh")
    with pytest.raises(ValueError):
        asmc.AsmcParams(adaptation="sigma")
    with pytest.raises(ValueError):
        asmc.AsmcParams(C=(2.0, 0.0, 2.0))
    with pytest.raises(ValueError):
        asmc.AsmcParams(ka_max=0.05)  # below K0
    assert asmc.initial_state(asmc.AsmcParams.paper()).Ka == (0.1, 0.1, 0.1)

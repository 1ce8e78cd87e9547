"""Adaptive sliding-mode attitude control, exactly as the seed paper specifies it (eqs. 5–25).

Notation follows the paper: D̃, Ω̃ are the attitude and angular-velocity errors (eqs. 6–7), x1 = g̃ the Gibbs
vector of D̃ (eqs. 9–11), x2 = Ω̃, B = −D̃ J⁻¹, s = C x1 + f1 (eq. 16), the control law is eq. (24) and the gain
adaptation eq. (25). J is diagonal (the airframe's principal inertia); C, K0, Γ are diagonal and given by their
diagonals.

Options beyond the paper (all off in :meth:`AsmcParams.paper`; see each field):
- ``switching="boundary_layer"``: sat(s/ε) replaces sign(s), trading exact sliding for less chattering;
- ``adaptation="dead_zone"``: K̇a = 0 while |s_i| < ε, so sampling noise inside the layer does not grow the
  gain forever (the paper notes it grows when sampled);
- ``ka_max``: cap on every Ka_ii (the flight stack's lifecycle, docs/conventions.md, Controller);
- ``torque_limit``: clip the torque command to what the X frame can deliver;
- ``large_error_mode``: keeps the Gibbs vector finite near ϑ = π and fixes the turn direction (see
  :func:`step`).

Non-finite samples (not in the paper): a NaN or infinite attitude, rate or reference, or an s that overflows, is
flagged ``AsmcOutput.invalid`` and commands zero torque; Ka and the slew keep their last good values (see
:func:`step` and :func:`adapt`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import (
    ZERO3,
    Mat3,
    Vec3,
    add,
    clip,
    cross,
    dot,
    hadamard,
    mat_mul_t,
    mat_t_vec,
    mat_vec,
    sign,
    sub,
)
from autopilot.common.rotations import (
    dcm_from_quat,
    gibbs_from_dcm,
    quat_from_dcm,
    rotation_angle,
)
from autopilot.control import reference
from autopilot.paramspec import RPY, enum, own, unlimited_at

# Smallest 1 + tr D̃ used in eq. (11): keeps g̃ finite (|g̃| ≤ 2/1e-9) when the pure law meets ϑ = π.
GIBBS_MIN_DENOMINATOR = 1e-9


SWITCHING = ("sign", "boundary_layer")  # ASMC_SW: sign(s) (the paper's) or sat(s/ε)
ADAPTATION = ("pure", "dead_zone")  # ASMC_ADAPT: eq. (25), or no adaptation inside ε


@python_class
@dataclass(frozen=True)
class AsmcParams:
    C: Vec3 = own((2.0, 2.0, 2.0), "ASMC_C", 0.01, 50.0, "", "sliding-surface gain C (eq. 16)", axes=RPY)
    K0: Vec3 = own((0.1, 0.1, 0.1), "ASMC_K0", 1e-4, 100.0, "", "initial switching gain K0 = Ka(0) (eq. 25)", axes=RPY)
    Gamma: Vec3 = own((0.01, 0.01, 0.01), "ASMC_GAM", 0.0, 100.0, "", "adaptation rate Γ (eq. 25)", axes=RPY)
    switching: str = own(
        "sign", "ASMC_SW", doc="switching: 0 sign(s) (paper), 1 boundary layer sat(s/eps)", conv=enum(SWITCHING)
    )
    adaptation: str = own(
        "pure", "ASMC_ADAPT", doc="adaptation: 0 pure (eq. 25), 1 dead zone inside eps", conv=enum(ADAPTATION)
    )
    boundary_layer: float = own(
        0.01, "ASMC_EPS", 1e-5, 1.0, "", "boundary layer / dead zone width eps of both options above"
    )
    ka_max: float = own(2.0, "ASMC_KA_MAX", 1e-3, 1e6, "", "cap on each Ka (1e6 = no cap)", conv=unlimited_at(1e6))
    # docs/conventions.md, Controller
    gate_adaptation: bool = own(True, "ASMC_GATE", doc="adapt only when armed, airborne and not saturated")
    torque_limit: Vec3 | None = None  # N m per axis, None = no clip (the allocator still clips rotors)
    large_error_mode: bool = own(True, "ASMC_LARGE", doc="large-error mode near 180 deg")
    large_error_enter_deg: float = 60.0  # enter when the angle of D̃ exceeds this
    large_error_exit_deg: float = 0.5  # leave when the internal slew is this close to D̄
    slew: reference.ReferenceParams = field(default_factory=reference.ReferenceParams)

    def __post_init__(self) -> None:
        if self.switching not in SWITCHING:
            raise ValueError(f"switching must be 'sign' or 'boundary_layer', not {self.switching!r}")
        if self.adaptation not in ADAPTATION:
            raise ValueError(f"adaptation must be 'pure' or 'dead_zone', not {self.adaptation!r}")
        if min(self.C) <= 0 or min(self.K0) <= 0 or min(self.Gamma) < 0:
            raise ValueError("C and K0 must be positive definite and Gamma non-negative")
        if not self.boundary_layer > 0 or not self.ka_max >= max(self.K0):
            raise ValueError("boundary_layer must be > 0 and ka_max ≥ K0")

    @classmethod
    def paper(cls) -> AsmcParams:
        """The pure law of eqs. (24)–(25) with the paper's gains: no cap, no gating, no large-error mode."""
        return cls(ka_max=math.inf, gate_adaptation=False, large_error_mode=False)


class AsmcState(NamedTuple):
    Ka: Vec3  # diagonal of the adaptive switching gain
    slew: reference.ReferenceState | None = None  # active only in the large-error mode


class AsmcOutput(NamedTuple):
    torque: Vec3  # T̄ = u, N m, body frame
    s: Vec3  # sliding variable, eq. (16)
    gibbs: Vec3  # x1 = g̃ against the target actually tracked
    error_angle: float  # ϑ of D̃ against the D̄ given, rad
    large_error: bool  # the large-error mode is steering
    invalid: bool = False  # a non-finite input or s: zero torque, state kept (see step)


def initial_state(p: AsmcParams) -> AsmcState:
    """Ka = K0 (on arming, docs/conventions.md, Controller)."""
    return AsmcState(p.K0, None)


# --- paper equations -------------------------------------------------------------------------------------------


def attitude_error(D_bar: Mat3, D: Mat3) -> Mat3:
    """D̃ = D̄ Dᵀ, eq. (6)."""
    return mat_mul_t(D_bar, D)


def rate_error(D_tilde: Mat3, Omega_bar: Vec3, Omega: Vec3) -> Vec3:
    """Ω̃ = Ω̄ − D̃ Ω, eq. (7)."""
    return sub(Omega_bar, mat_vec(D_tilde, Omega))


def gibbs(D_tilde: Mat3) -> Vec3:
    """x1 = g̃ of D̃, eq. (11), kept finite at ϑ = π."""
    return gibbs_from_dcm(D_tilde, GIBBS_MIN_DENOMINATOR)


def kinematics_matrix(g: Vec3) -> Mat3:
    """½ (g gᵀ + [g×] + I) of eq. (12); it is also ∂f1/∂x2."""
    g1, g2, g3 = g
    return (
        0.5 * (g1 * g1 + 1.0),
        0.5 * (g1 * g2 - g3),
        0.5 * (g1 * g3 + g2),
        0.5 * (g2 * g1 + g3),
        0.5 * (g2 * g2 + 1.0),
        0.5 * (g2 * g3 - g1),
        0.5 * (g3 * g1 - g2),
        0.5 * (g3 * g2 + g1),
        0.5 * (g3 * g3 + 1.0),
    )


def f1(g: Vec3, w: Vec3) -> Vec3:
    """f1(x1, x2) = ½ (g gᵀ + [g×] + I) Ω̃, eqs. (12) and (14)."""
    gw = dot(g, w)
    c = cross(g, w)
    return (0.5 * (g[0] * gw + c[0] + w[0]), 0.5 * (g[1] * gw + c[1] + w[1]), 0.5 * (g[2] * gw + c[2] + w[2]))


def jacobian_f1_x1(g: Vec3, w: Vec3) -> Mat3:
    """∂f1/∂x1 = ½ ((gᵀΩ̃) I + g Ω̃ᵀ − [Ω̃×])."""
    gw = dot(g, w)
    g1, g2, g3 = g
    w1, w2, w3 = w
    return (
        0.5 * (gw + g1 * w1),
        0.5 * (g1 * w2 + w3),
        0.5 * (g1 * w3 - w2),
        0.5 * (g2 * w1 - w3),
        0.5 * (gw + g2 * w2),
        0.5 * (g2 * w3 + w1),
        0.5 * (g3 * w1 + w2),
        0.5 * (g3 * w2 - w1),
        0.5 * (gw + g3 * w3),
    )


def jacobian_f1_x2(g: Vec3) -> Mat3:
    """∂f1/∂x2 = ½ (g gᵀ + [g×] + I)."""
    return kinematics_matrix(g)


def body_rate(D_tilde: Mat3, Omega_bar: Vec3, w: Vec3) -> Vec3:
    """Ω̌ = D̃ᵀ (Ω̄ − Ω̃), which equals the body rate Ω (definition under eq. 15)."""
    return mat_t_vec(D_tilde, sub(Omega_bar, w))


def input_matrix(D_tilde: Mat3, J: Vec3) -> Mat3:
    """B(x2) = −D̃ J⁻¹ (J diagonal), eq. (15)."""
    d = D_tilde
    i1, i2, i3 = 1.0 / J[0], 1.0 / J[1], 1.0 / J[2]
    return (-d[0] * i1, -d[1] * i2, -d[2] * i3, -d[3] * i1, -d[4] * i2, -d[5] * i3, -d[6] * i1, -d[7] * i2, -d[8] * i3)


def f2(D_tilde: Mat3, J: Vec3, Omega_bar: Vec3, dOmega_bar: Vec3, w: Vec3) -> Vec3:
    """f2 = −B [Ω̌×] J Ω̌ + [Ω̃×] Ω̄ + dΩ̄/dt, eq. (15); −B v = D̃ J⁻¹ v."""
    oc = body_rate(D_tilde, Omega_bar, w)
    gyro = cross(oc, hadamard(J, oc))
    a = mat_vec(D_tilde, (gyro[0] / J[0], gyro[1] / J[1], gyro[2] / J[2]))
    return add(add(a, cross(w, Omega_bar)), dOmega_bar)


def sliding_variable(C: Vec3, g: Vec3, f1_value: Vec3) -> Vec3:
    """s = C x1 + f1(x1, x2), eq. (16)."""
    return (C[0] * g[0] + f1_value[0], C[1] * g[1] + f1_value[1], C[2] * g[2] + f1_value[2])


def switching_term(p: AsmcParams, s: Vec3) -> Vec3:
    """sign(s) of eq. (24), or sat(s/ε) with the boundary-layer option."""
    if p.switching == "sign":
        return (sign(s[0]), sign(s[1]), sign(s[2]))
    k = 1.0 / p.boundary_layer
    return (clip(k * s[0], -1.0, 1.0), clip(k * s[1], -1.0, 1.0), clip(k * s[2], -1.0, 1.0))


def control_law(
    D_tilde: Mat3, J: Vec3, C: Vec3, Ka: Vec3, g: Vec3, w: Vec3, f1v: Vec3, f2_value: Vec3, switching: Vec3
) -> Vec3:
    """u = −(∂f1/∂x2 B)⁻¹ (C f1 + ∂f1/∂x1 f1 + ∂f1/∂x2 f2 + Ka sign(s)), eq. (24).

    With M = ∂f1/∂x2, M⁻¹ = 2 (I − [g×]) / (1 + gᵀg) and B⁻¹ = −J D̃ᵀ, so the law is evaluated as
    u = J D̃ᵀ (M⁻¹ (C f1 + ∂f1/∂x1 f1 + Ka sign(s)) + f2), with no matrix inversion. ``f1v`` = f1(g, Ω̃).
    """
    jf = mat_vec(jacobian_f1_x1(g, w), f1v)
    v = (
        C[0] * f1v[0] + jf[0] + Ka[0] * switching[0],
        C[1] * f1v[1] + jf[1] + Ka[1] * switching[1],
        C[2] * f1v[2] + jf[2] + Ka[2] * switching[2],
    )
    k = 2.0 / (1.0 + dot(g, g))
    gv = cross(g, v)
    minv_v = (k * (v[0] - gv[0]), k * (v[1] - gv[1]), k * (v[2] - gv[2]))
    return hadamard(J, mat_t_vec(D_tilde, add(minv_v, f2_value)))


def adapt(p: AsmcParams, Ka: Vec3, s: Vec3, dt: float) -> Vec3:
    """K̇a = Γ |s|, eq. (25), integrated over one sample; optional dead zone and cap.

    A component whose increment Γ |s_i| dt is not finite (NaN or infinite s_i or dt) keeps its last value: the cap
    cannot guard it, ``min(nan, ka_max)`` is NaN and would stay NaN until the next arming.
    """
    a1, a2, a3 = abs(s[0]), abs(s[1]), abs(s[2])
    if p.adaptation == "dead_zone":
        eps = p.boundary_layer
        a1, a2, a3 = (a1 if a1 >= eps else 0.0), (a2 if a2 >= eps else 0.0), (a3 if a3 >= eps else 0.0)
    g, cap = p.Gamma, p.ka_max
    d1, d2, d3 = g[0] * a1 * dt, g[1] * a2 * dt, g[2] * a3 * dt
    return (
        min(Ka[0] + d1, cap) if math.isfinite(d1) else Ka[0],
        min(Ka[1] + d2, cap) if math.isfinite(d2) else Ka[1],
        min(Ka[2] + d3, cap) if math.isfinite(d3) else Ka[2],
    )


# --- one control step -----------------------------------------------------------------------------------------

_NAN3 = (math.nan, math.nan, math.nan)


def _finite(*vectors: tuple[float, ...]) -> bool:
    # Loops rather than all(map(...)): compiled, they run on unboxed floats without a call per element.
    for v in vectors:
        for x in v:
            if not math.isfinite(x):
                return False
    return True


def _law(
    p: AsmcParams, J: Vec3, Ka: Vec3, D_tilde: Mat3, Omega: Vec3, Omega_bar: Vec3, dOmega_bar: Vec3
) -> tuple[Vec3, Vec3, Vec3]:
    """(u, s, x1) of eqs. (7), (11), (14)–(16) and (24) in one frame.

    The same operations in the same order as :func:`rate_error`, :func:`gibbs`, :func:`f1`,
    :func:`sliding_variable`, :func:`switching_term`, :func:`f2` and :func:`control_law` composed (so the same
    bits: tests/unit/autopilot/control/test_asmc_fused.py compares them), without their calls and tuples: this runs
    every control step."""
    d0, d1, d2, d3, d4, d5, d6, d7, d8 = D_tilde
    o0, o1, o2 = Omega
    b0, b1, b2 = Omega_bar
    # Ω̃ = Ω̄ − D̃ Ω, eq. (7)
    w0 = b0 - (d0 * o0 + d1 * o1 + d2 * o2)
    w1 = b1 - (d3 * o0 + d4 * o1 + d5 * o2)
    w2 = b2 - (d6 * o0 + d7 * o1 + d8 * o2)
    # x1 = g̃, eq. (11)
    den = 1.0 + d0 + d4 + d8
    if den < GIBBS_MIN_DENOMINATOR:
        den = GIBBS_MIN_DENOMINATOR
    g0, g1, g2 = (d5 - d7) / den, (d6 - d2) / den, (d1 - d3) / den
    # f1, eq. (14)
    gw = g0 * w0 + g1 * w1 + g2 * w2
    f0 = 0.5 * (g0 * gw + (g1 * w2 - g2 * w1) + w0)
    f1_ = 0.5 * (g1 * gw + (g2 * w0 - g0 * w2) + w1)
    f2_ = 0.5 * (g2 * gw + (g0 * w1 - g1 * w0) + w2)
    # s, eq. (16)
    C = p.C
    s = (C[0] * g0 + f0, C[1] * g1 + f1_, C[2] * g2 + f2_)
    sw = switching_term(p, s)
    # f2, eq. (15): Ω̌ = D̃ᵀ (Ω̄ − Ω̃), then D̃ J⁻¹ (Ω̌ × J Ω̌) + Ω̃ × Ω̄ + dΩ̄/dt
    u0, u1, u2 = b0 - w0, b1 - w1, b2 - w2
    c0 = d0 * u0 + d3 * u1 + d6 * u2
    c1 = d1 * u0 + d4 * u1 + d7 * u2
    c2 = d2 * u0 + d5 * u1 + d8 * u2
    J0, J1, J2 = J
    h0, h1, h2 = J0 * c0, J1 * c1, J2 * c2
    y0, y1, y2 = (c1 * h2 - c2 * h1) / J0, (c2 * h0 - c0 * h2) / J1, (c0 * h1 - c1 * h0) / J2
    a0, a1, a2 = dOmega_bar
    e0 = d0 * y0 + d1 * y1 + d2 * y2 + (w1 * b2 - w2 * b1) + a0
    e1 = d3 * y0 + d4 * y1 + d5 * y2 + (w2 * b0 - w0 * b2) + a1
    e2 = d6 * y0 + d7 * y1 + d8 * y2 + (w0 * b1 - w1 * b0) + a2
    # u, eq. (24): J D̃ᵀ (M⁻¹ (C f1 + ∂f1/∂x1 f1 + Ka sign(s)) + f2)
    j0 = 0.5 * (gw + g0 * w0) * f0 + 0.5 * (g0 * w1 + w2) * f1_ + 0.5 * (g0 * w2 - w1) * f2_
    j1 = 0.5 * (g1 * w0 - w2) * f0 + 0.5 * (gw + g1 * w1) * f1_ + 0.5 * (g1 * w2 + w0) * f2_
    j2 = 0.5 * (g2 * w0 + w1) * f0 + 0.5 * (g2 * w1 - w0) * f1_ + 0.5 * (gw + g2 * w2) * f2_
    v0 = C[0] * f0 + j0 + Ka[0] * sw[0]
    v1 = C[1] * f1_ + j1 + Ka[1] * sw[1]
    v2 = C[2] * f2_ + j2 + Ka[2] * sw[2]
    k = 2.0 / (1.0 + (g0 * g0 + g1 * g1 + g2 * g2))
    t0 = k * (v0 - (g1 * v2 - g2 * v1)) + e0
    t1 = k * (v1 - (g2 * v0 - g0 * v2)) + e1
    t2 = k * (v2 - (g0 * v1 - g1 * v0)) + e2
    u = (J0 * (d0 * t0 + d3 * t1 + d6 * t2), J1 * (d1 * t0 + d4 * t1 + d7 * t2), J2 * (d2 * t0 + d5 * t1 + d8 * t2))
    return u, s, (g0, g1, g2)


def step(
    p: AsmcParams,
    J: Vec3,
    st: AsmcState,
    D: Mat3,
    Omega: Vec3,
    D_bar: Mat3,
    Omega_bar: Vec3,
    dOmega_bar: Vec3,
    dt: float,
    adapt_gain: bool = True,
) -> tuple[AsmcOutput, AsmcState]:
    """Torque for the current sample and the state for the next one.

    Large-error mode: when the angle of D̃ exceeds ``large_error_enter_deg`` the controller stops using D̄
    directly. It starts an internal slew reference at the vehicle's own attitude and rate (so s starts at 0 and
    the Gibbs vector stays small), drives that slew towards D̄ with bounded rate and acceleration and a turn
    direction that cannot flip, and tracks the slew with the unchanged law. It hands back to D̄ once the slew is
    within ``large_error_exit_deg`` of it.

    Non-finite sample: when an input (D, Ω, D̄, Ω̄, dΩ̄/dt) or the resulting s or u is NaN or infinite, the output
    is flagged ``invalid``, the torque is zero and the returned state is ``st`` unchanged (Ka keeps its last good
    value, the slew does not advance); the next good sample continues from there. Zero rather than the last
    torque: eq. (24)'s torque switches with sign(s) every few samples, so the last one is one side of the
    chattering, not an estimate of what is needed, and holding it over a persistent fault would be a constant
    torque kick; zero torque only leaves the collective thrust for that sample. Reporting is the caller's job.
    """
    if not _finite(D, Omega, D_bar, Omega_bar, dOmega_bar):
        return AsmcOutput(ZERO3, _NAN3, _NAN3, math.nan, st.slew is not None, True), st
    D_tilde = attitude_error(D_bar, D)
    error_angle = rotation_angle(D_tilde)
    slew = st.slew
    if p.large_error_mode and slew is None and error_angle > math.radians(p.large_error_enter_deg):
        slew = reference.restart(quat_from_dcm(D), Omega)
    if slew is not None:
        q_bar = quat_from_dcm(D_bar)
        gap = rotation_angle(attitude_error(D_bar, dcm_from_quat(slew.q)))
        if gap < math.radians(p.large_error_exit_deg):
            slew = None
    if slew is None:
        u, s, g = _law(p, J, st.Ka, D_tilde, Omega, Omega_bar, dOmega_bar)
        next_slew = None
    else:
        u, s, g = _law(p, J, st.Ka, attitude_error(dcm_from_quat(slew.q), D), Omega, slew.rate, slew.accel)
        next_slew = reference.step(p.slew, slew, q_bar, dt)
    if not _finite(s, u):
        return AsmcOutput(ZERO3, s, g, error_angle, st.slew is not None, True), st
    if p.torque_limit is not None:
        lim = p.torque_limit
        u = (max(-lim[0], min(lim[0], u[0])), max(-lim[1], min(lim[1], u[1])), max(-lim[2], min(lim[2], u[2])))
    Ka = adapt(p, st.Ka, s, dt) if adapt_gain else st.Ka
    out = AsmcOutput(u, s, g, error_angle, slew is not None)
    return out, AsmcState(Ka, next_slew)


__all__ = [
    "AsmcOutput",
    "AsmcParams",
    "AsmcState",
    "adapt",
    "attitude_error",
    "body_rate",
    "control_law",
    "f1",
    "f2",
    "gibbs",
    "initial_state",
    "input_matrix",
    "jacobian_f1_x1",
    "jacobian_f1_x2",
    "kinematics_matrix",
    "rate_error",
    "sliding_variable",
    "step",
    "switching_term",
]

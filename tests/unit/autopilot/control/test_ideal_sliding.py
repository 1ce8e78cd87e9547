"""Ideal sliding (paper §3): eq. (4) with the ASMC torque applied directly, sampled at Ts = 1e-4 s, no disturbance.

Each |s_i| must enter the band 2·Ka_ii·Ts within |s_i(0)| / K0_ii and stay there.

The paper's trace-based reaching-time bound (eqs. 21–22, t_r ≤ Σ|s_i(0)| / tr K with β = √2 tr K) is checked too.
Its proof needs signᵀ(s) K sign(s) = tr K, true only while no s_i is zero. It therefore fails when a component
starts at zero (docs/vehicle-model.md §6: 5.4 s against a bound of 1.8 s), and more generally as soon as components
reach zero at different times: it holds only when every |s_i(0)| / K_ii is the same. The per-axis bound
|s_i(0)| / K0_ii always holds. These tests record both facts, so a change in behaviour is noticed.
"""

import math

import numpy as np
import pytest

from autopilot.common.rotations import dcm_from_quat, quat_from_rotvec, quat_mul, quat_normalize
from autopilot.control import asmc

J = (0.015, 0.015, 0.02)
TS = 1e-4


def _rigid_body_step(q, w, torque, h):
    """One RK4 step of q̇ = ½ q ⊗ (0, Ω), Ω̇ = J⁻¹(−Ω×JΩ + T) with T held (eq. 4)."""

    def f(q, w):
        qd = quat_mul(q, (0.0, *w))
        Jw = (J[0] * w[0], J[1] * w[1], J[2] * w[2])
        c = np.cross(w, Jw)
        return tuple(0.5 * x for x in qd), tuple((torque[i] - c[i]) / J[i] for i in range(3))

    def add(a, b, k):
        return tuple(x + k * y for x, y in zip(a, b))

    q1, w1 = f(q, w)
    q2, w2 = f(add(q, q1, h / 2), add(w, w1, h / 2))
    q3, w3 = f(add(q, q2, h / 2), add(w, w2, h / 2))
    q4, w4 = f(add(q, q3, h), add(w, w3, h))
    qn = tuple(q[i] + h / 6 * (q1[i] + 2 * q2[i] + 2 * q3[i] + q4[i]) for i in range(4))
    wn = tuple(w[i] + h / 6 * (w1[i] + 2 * w2[i] + 2 * w3[i] + w4[i]) for i in range(3))
    return quat_normalize(qn), wn


def _fly(error_rotvec, duration):
    p = asmc.AsmcParams.paper()
    st = asmc.initial_state(p)
    q = (1.0, 0.0, 0.0, 0.0)
    w = (0.0, 0.0, 0.0)
    D_bar = dcm_from_quat(quat_from_rotvec(error_rotvec))
    n = round(duration / TS)
    s_hist = np.empty((n, 3))
    ka_hist = np.empty((n, 3))
    for k in range(n):
        out, st = asmc.step(p, J, st, dcm_from_quat(q), w, D_bar, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), TS)
        s_hist[k] = out.s
        ka_hist[k] = st.Ka
        q, w = _rigid_body_step(q, w, out.torque, TS)
    return s_hist, ka_hist, p


def _reaching_times(s_hist, ka_hist):
    """First sample from which |s_i| stays inside 2·Ka_ii·Ts to the end (None if it never settles)."""
    out = []
    for i in range(3):
        inside = np.abs(s_hist[:, i]) <= 2.0 * ka_hist[:, i] * TS
        outside = np.nonzero(~inside)[0]
        k = 0 if outside.size == 0 else outside[-1] + 1
        out.append(None if k >= len(inside) else k * TS)
    return out


def test_every_component_reaches_its_band_within_its_bound():
    s_hist, ka_hist, p = _fly((0.06, -0.09, 0.12), duration=1.6)
    s0 = np.abs(s_hist[0])
    assert np.all(s0 > 0.05)
    times = _reaching_times(s_hist, ka_hist)
    for i in range(3):
        bound = s0[i] / p.K0[i]
        assert times[i] is not None and times[i] <= bound, (i, times[i], bound)
        assert times[i] > 0.8 * bound  # the reaching law really is the slow ṡ = −Ka sign(s), not something faster
    # Unequal |s_i(0)|: the trace bound (0.9 s here) is shorter than the slowest component's reaching time.
    trace_bound = s0.sum() / sum(p.K0)
    assert max(times) > 1.2 * trace_bound


def test_trace_bound_holds_when_all_components_reach_together():
    a = 0.1 / math.sqrt(3.0)
    s_hist, ka_hist, p = _fly((a, a, a), duration=1.0)
    s0 = np.abs(s_hist[0])
    assert np.allclose(s0, s0[0], rtol=1e-9)
    times = _reaching_times(s_hist, ka_hist)
    assert max(times) <= s0.sum() / sum(p.K0) + TS


def test_trace_bound_fails_when_a_component_starts_at_zero():
    # Pure yaw error of 30.2°: s(0) = (0, 0, 0.54), the case of docs/vehicle-model.md §6.
    s_hist, ka_hist, p = _fly((0.0, 0.0, 2.0 * math.atan(0.27)), duration=5.7)
    s0 = np.abs(s_hist[0])
    assert s0[0] < 1e-12 and s0[1] < 1e-12 and s0[2] == pytest.approx(0.54, rel=1e-3)
    times = _reaching_times(s_hist, ka_hist)
    assert times[2] is not None and times[2] <= s0[2] / p.K0[2]  # the per-axis bound holds
    trace_bound = s0.sum() / sum(p.K0)  # eq. (22) with β = √2 tr K: 1.8 s
    assert trace_bound == pytest.approx(1.8, rel=1e-3)
    assert times[2] > 2.5 * trace_bound  # documented failure of eqs. 21–22: the true time is ~5.4 s


def test_gain_adaptation_is_monotone_and_follows_eq_25():
    s_hist, ka_hist, p = _fly((0.06, -0.09, 0.12), duration=0.5)
    assert np.all(np.diff(ka_hist, axis=0) >= 0)
    # Ka(t) = K0 + Γ Σ |s| Ts (explicit Euler of eq. 25)
    expected = np.array(p.K0) + np.array(p.Gamma) * np.cumsum(np.abs(s_hist), axis=0) * TS
    assert np.allclose(ka_hist, expected, rtol=1e-12, atol=1e-15)

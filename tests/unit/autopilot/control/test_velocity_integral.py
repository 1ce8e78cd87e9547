"""PX4's velocity integrator (MPC_XY_VEL_I_ACC, MPC_Z_VEL_I_ACC) in the envelope's velocity loop, as pure math
(envelope.velocity_integral, position.thrust_attitude_envelope with an integral), against formulas written out
here: the PI law when nothing saturates, a steady disturbance rejected by the closed loop, and PX4's anti-windup
(the vertical freeze, the ±g clamp, the horizontal tracking term's fixed point)."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.common.airframe import Airframe
from autopilot.control import envelope
from autopilot.control.envelope import EnvelopeParams, Limits
from autopilot.control.position import PositionParams, thrust_attitude_envelope

AF = Airframe()
ENV = EnvelopeParams()
P = PositionParams(K3=envelope.PX4_K3, K4=envelope.PX4_K4, Kpr=envelope.PX4_KPR)
LIMITS = Limits(5.0, ENV.z_v_auto_up, ENV.z_v_auto_dn, math.radians(ENV.tilt_max_deg), AF.max_collective_thrust)
DT = 0.01
G = AF.gravity


def _fly(velocity, integral, hold=(0.0, 0.0, -5.0), position=(0.0, 0.0, -5.0), previous=None, limits=LIMITS):
    """One step holding ``hold`` (the velocity setpoint starts where the error puts it unless ``previous``)."""
    previous = previous if previous is not None else (0.0, 0.0, 0.0)
    return thrust_attitude_envelope(P, ENV, limits, AF.mass, G, hold, (0.0, 0.0, 0.0), position, velocity, 0.0,
                                    previous, DT, None, integral)  # fmt: skip


def test_the_defaults_are_px4s():
    assert (ENV.vel_i_xy, ENV.vel_i_z) == (0.4, 2.0)


small = st.floats(-0.5, 0.5, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(v=st.tuples(small, small, small), i=st.tuples(small, small, small))
def test_unsaturated_the_law_is_p_plus_i_and_the_integral_steps_by_ki_e_dt(v, i):
    out = _fly(v, i)
    e = [0.0 - x for x in v]  # at the held position the velocity setpoint is zero
    k4 = envelope.PX4_K4
    ax, ay, az = k4[0] * e[0] + i[0], k4[1] * e[1] + i[1], k4[2] * e[2] + i[2]
    f = (AF.mass * ax, AF.mass * ay, AF.mass * (az - G))  # NED force, up negative
    assert out.command.thrust == pytest.approx(math.sqrt(sum(c * c for c in f)), rel=1e-12)
    # acos near zero: ~1e-8 rad resolution
    assert math.tan(out.command.tilt) == pytest.approx(math.hypot(f[0], f[1]) / -f[2], rel=1e-9, abs=1e-7)
    expected = (i[0] + ENV.vel_i_xy * e[0] * DT, i[1] + ENV.vel_i_xy * e[1] * DT, i[2] + ENV.vel_i_z * e[2] * DT)
    assert out.integral == pytest.approx(expected, abs=1e-15)


def test_without_an_integral_the_output_is_the_p_law_and_carries_none():
    v = (0.3, -0.2, 0.1)
    with_zero = _fly(v, (0.0, 0.0, 0.0))
    without = _fly(v, None)
    assert without.integral == (0.0, 0.0, 0.0)
    assert with_zero.command.thrust == pytest.approx(without.command.thrust, rel=1e-15)
    assert with_zero.command.tilt == pytest.approx(without.command.tilt, abs=1e-15)


def test_a_steady_disturbance_leaves_no_velocity_error_and_the_integral_cancels_it():
    """v̇ = F/m + d along each axis (the thrust's own vertical part against gravity): with the P law alone the
    velocity settles at d / K4 off; with the integral it settles at zero and the integral at −d."""
    d = (-0.6, 0.4, 0.8)  # m/s², e.g. a steady drag
    for integral in ((0.0, 0.0, 0.0), None):
        v, i = [0.0, 0.0, 0.0], integral
        v_sp = (0.0, 0.0, 0.0)
        for _ in range(6000):  # 60 s
            out = thrust_attitude_envelope(P, ENV, LIMITS, AF.mass, G, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0),
                                           (0.0, 0.0, -5.0), tuple(v), 0.0, v_sp, DT, None, i)  # fmt: skip
            n = out.command.D_bar[6:9]  # the body z axis in world components, D̄ᵀ e3 = −F/‖F‖ (row-major D̄)
            f = [-out.command.thrust * c for c in n]
            acc = (f[0] / AF.mass + d[0], f[1] / AF.mass + d[1], f[2] / AF.mass + G + d[2])
            v = [v[k] + acc[k] * DT for k in range(3)]
            i = out.integral if i is not None else None
        if integral is None:
            k4 = envelope.PX4_K4
            assert v == pytest.approx([d[0] / k4[0], d[1] / k4[1], d[2] / k4[2]], rel=1e-3)
        else:
            assert v == pytest.approx([0.0, 0.0, 0.0], abs=1e-4)
            assert i == pytest.approx([-d[0], -d[1], -d[2]], abs=1e-4)


def test_vertical_integral_freezes_against_a_saturated_thrust_and_stays_within_g():
    e_down, e_up = (0.0, 0.0, 1.0), (0.0, 0.0, -1.0)
    i = (0.0, 0.0, 3.0)
    step = envelope.velocity_integral
    assert step(i, e_down, (0, 0), (0, 0), True, False, ENV, 1.8, G, DT)[2] == 3.0  # at the minimum, wants less
    assert step(i, e_up, (0, 0), (0, 0), True, False, ENV, 1.8, G, DT)[2] == pytest.approx(3.0 - 2.0 * DT)
    assert step(i, e_up, (0, 0), (0, 0), False, True, ENV, 1.8, G, DT)[2] == 3.0  # at the maximum, wants more
    assert step(i, e_down, (0, 0), (0, 0), False, True, ENV, 1.8, G, DT)[2] == pytest.approx(3.0 + 2.0 * DT)
    assert step((0.0, 0.0, G - 1e-3), (0, 0, 10.0), (0, 0), (0, 0), False, False, ENV, 1.8, G, DT)[2] == G
    assert step((0.0, 0.0, -G + 1e-3), (0, 0, -10.0), (0, 0), (0, 0), False, False, ENV, 1.8, G, DT)[2] == -G


def test_a_thrust_asked_beyond_its_limits_is_flagged_to_the_integral():
    """Far below the held height the climb asks for more than the maximum thrust: the vertical integral does not
    grow; far above, the descent asks for less than the minimum: it does not shrink."""
    p = PositionParams(K3=envelope.PX4_K3, K4=envelope.PX4_K4, Kpr=envelope.PX4_KPR, vertical_force_max=AF.mass * G)
    for v_z in (40.0, -40.0):
        out = thrust_attitude_envelope(p, ENV, LIMITS, AF.mass, G, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0),
                                       (0.0, 0.0, -5.0), (0.0, 0.0, v_z), 0.0, (0.0, 0.0, 0.0), DT, None,
                                       (0.0, 0.0, 0.0))  # fmt: skip
        assert out.integral[2] == 0.0, v_z


def test_horizontal_tracking_anti_windup_settles_where_the_formula_says():
    """A vehicle held far from its setpoint speed (the velocity error constant, the acceleration saturated in the
    tilt cone): the integral settles where e − (2 / P)(P e + I − a_lim) = 0, I = a_lim − P e / 2, instead of
    growing without bound."""
    velocity = (-30.0, 0.0, 0.0)  # 30 m/s south with the setpoint near zero: the law asks for far more than 45°
    i: tuple[float, float, float] = (0.0, 0.0, 0.0)
    for _ in range(20000):
        out = _fly(velocity, i)
        i = out.integral
    k4 = envelope.PX4_K4[0]
    e = out.velocity_setpoint[0] - velocity[0]
    up = out.command.thrust * math.cos(out.command.tilt)
    a_lim = up * math.tan(LIMITS.tilt) / AF.mass  # the horizontal acceleration the cone leaves (direction north)
    assert out.command.tilt == pytest.approx(LIMITS.tilt, abs=1e-9)
    assert i[0] == pytest.approx(a_lim - k4 * e / 2.0, rel=1e-6)
    assert i[1] == pytest.approx(0.0, abs=1e-12)

"""The manual modes' stick law against PX4's formulas written out independently (flight_mode_manager Sticks,
FlightTaskManualPosition/Altitude, StickYaw, StickTiltXY; mathlib expo and deadzone)."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.control import sticks as law
from autopilot.control.sticks import StickParams, Sticks

P = StickParams()
unit = st.floats(-1.0, 1.0)


def px4_curve(x, e, dz):
    """expo(deadzone(x)): zero within dz, (|x| − dz)/(1 − dz) with x's sign beyond, then (1 − e) y + e y³."""
    x = min(1.0, max(-1.0, x))
    y = 0.0 if abs(x) <= dz else math.copysign((abs(x) - dz) / (1.0 - dz), x)
    return (1.0 - e) * y + e * y**3


def test_px4_sitl_defaults():
    assert (P.hold_deadzone, P.xy_expo, P.z_expo, P.yaw_expo) == (0.1, 0.6, 0.6, 0.6)
    assert (P.vel_manual, P.z_vel_max_up, P.z_vel_max_dn, P.yaw_rate_max, P.tilt_max) == (10.0, 3.0, 1.5, 150.0, 35.0)
    assert (P.hold_max_xy, P.hold_max_z) == (0.8, 0.6)


@pytest.mark.parametrize("x", [0.0, 0.05, 0.1, -0.1, 0.099])
def test_deadzone_gives_exactly_zero(x):
    assert law.expo_deadzone(x, 0.6, 0.1) == 0.0


def test_known_points():
    # 0.6 stick: (0.6 − 0.1)/0.9 = 5/9, then 0.4·5/9 + 0.6·(5/9)³
    y = 5 / 9
    assert law.expo_deadzone(0.6, 0.6, 0.1) == pytest.approx(0.4 * y + 0.6 * y**3)
    assert law.expo_deadzone(1.0, 0.6, 0.1) == pytest.approx(1.0)
    assert law.expo_deadzone(-1.0, 0.6, 0.1) == pytest.approx(-1.0)
    assert law.expo_deadzone(3.0, 0.6, 0.1) == pytest.approx(1.0)  # clipped first


@given(unit, st.floats(0.0, 1.0), st.floats(0.0, 0.9))
def test_curve_matches_the_formula_and_is_odd_and_monotonic(x, e, dz):
    assert law.expo_deadzone(x, e, dz) == pytest.approx(px4_curve(x, e, dz), abs=1e-12)
    assert law.expo_deadzone(-x, e, dz) == pytest.approx(-law.expo_deadzone(x, e, dz), abs=1e-12)
    assert abs(law.expo_deadzone(x, e, dz)) <= 1.0 + 1e-12
    assert law.expo_deadzone(min(1.0, x + 0.01), e, dz) >= law.expo_deadzone(x, e, dz) - 1e-12


@given(unit, unit, st.floats(-math.pi, math.pi))
def test_position_mode_velocity(pitch, roll, yaw):
    fwd, right = px4_curve(pitch, 0.6, 0.1), px4_curve(roll, 0.6, 0.1)
    n = math.hypot(fwd, right)
    if n > 1.0:
        fwd, right = fwd / n, right / n
    want_n = (math.cos(yaw) * fwd - math.sin(yaw) * right) * 10.0
    want_e = (math.sin(yaw) * fwd + math.cos(yaw) * right) * 10.0
    vn, ve = law.horizontal_velocity(Sticks(pitch, roll, 0.0, 0.0), P, yaw)
    assert vn == pytest.approx(want_n, abs=1e-9) and ve == pytest.approx(want_e, abs=1e-9)
    assert math.hypot(vn, ve) <= 10.0 + 1e-9


def test_full_forward_is_mpc_vel_manual_along_the_heading():
    vn, ve = law.horizontal_velocity(Sticks(1.0, 0.0, 0.0, 0.0), P, math.pi / 2)  # facing east
    assert vn == pytest.approx(0.0, abs=1e-12) and ve == pytest.approx(10.0)
    vn, ve = law.horizontal_velocity(Sticks(1.0, 1.0, 0.0, 0.0), P, 0.0)  # diagonal: limited to unit length
    assert math.hypot(vn, ve) == pytest.approx(10.0)


@given(unit)
def test_climb_rate_uses_up_and_down_limits(thr):
    want = -(1.5 if thr < 0 else 3.0) * px4_curve(thr, 0.6, 0.1)
    assert law.climb_velocity(Sticks(0, 0, thr, 0), P) == pytest.approx(want, abs=1e-12)


def test_climb_extremes_and_centre():
    assert law.climb_velocity(Sticks(0, 0, 1.0, 0), P) == pytest.approx(-3.0)  # NED: up is negative
    assert law.climb_velocity(Sticks(0, 0, -1.0, 0), P) == pytest.approx(1.5)
    assert law.climb_velocity(Sticks(0, 0, 0.05, 0), P) == 0.0


@given(unit)
def test_yaw_rate(r):
    assert law.yaw_rate(Sticks(0, 0, 0, r), P) == pytest.approx(px4_curve(r, 0.6, 0.1) * math.radians(150.0))


def test_altitude_mode_tilt_has_no_deadzone_and_reaches_the_tilt_limit():
    an, ae = law.tilt_acceleration(Sticks(1.0, 0.0, 0.0, 0.0), P, 0.0, 9.81)
    assert math.degrees(math.atan2(an, 9.81)) == pytest.approx(35.0) and ae == pytest.approx(0.0)
    an, _ = law.tilt_acceleration(Sticks(0.05, 0.0, 0.0, 0.0), P, 0.0, 9.81)
    assert an == pytest.approx(0.05 * math.tan(math.radians(35.0)) * 9.81)


def test_takeoff_above_65_percent_throttle():
    # MANUAL_CONTROL z 650 ↔ zero-centred throttle 0.3
    assert not law.wants_takeoff(Sticks(0, 0, 0.3, 0))
    assert law.wants_takeoff(Sticks(0, 0, 0.302, 0))


def _accel_run(sticks, seconds, st=None, dt=0.01):
    st = st or law.acceleration_start((0.0, 0.0))
    out = []
    for _ in range(round(seconds / dt)):
        st, a = law.acceleration_step(st, sticks, P, 0.0, dt, 9.81)
        out.append((st, a))
    return st, out


def test_acceleration_mode_defaults_are_px4s():
    assert (P.pos_mode, P.acc_hor, P.jerk_max, P.tilt_max_air) == (4, 3.0, 8.0, 45.0)
    with pytest.raises(ValueError, match="MPC_POS_MODE"):
        StickParams(pos_mode=3)


def test_acceleration_mode_one_step_by_hand():
    # from rest, full forward, dt 0.1: the stick asks 2 × 3 = 6 m/s², the jerk limit lets 0.8 through; no drag yet
    st, (ax, ay) = law.acceleration_step(law.acceleration_start((0.0, 0.0)), Sticks(1.0, 0, 0, 0), P, 0.0, 0.1, 9.81)
    assert (ax, ay) == pytest.approx((0.8, 0.0)) and st.velocity == pytest.approx((0.08, 0.0))
    # moving at 4 m/s north with centred sticks: boost 1 + 0.1/0.9 (√10 − 1), drag 6/10 × boost × 4
    st0 = law.AccelerationXY((0.0, 0.0), (4.0, 0.0), 1.0)
    st, (ax, _) = law.acceleration_step(st0, CENTRE, P, 0.0, 0.1, 9.81)
    boost = 1.0 + 0.1 / 0.9 * (math.sqrt(10.0) - 1.0)
    assert st.boost == pytest.approx(boost)
    assert ax == pytest.approx(-0.6 * boost * 4.0) and st.velocity[0] == pytest.approx(4.0 - 0.06 * boost * 4.0)


CENTRE = Sticks(0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("stick", [0.3, 0.6, 1.0])
def test_acceleration_mode_settles_at_mpc_vel_manual_times_the_curve(stick):
    st, _ = _accel_run(Sticks(stick, 0.0, 0.0, 0.0), 40.0)
    # drag balances the stick: 6 c = 0.6 sqrt_linear(v), so v = 10 c, or (10 c)² below 1 m/s (square-root drag)
    x = 10.0 * px4_curve(stick, 0.6, 0.1)
    assert st.velocity[0] == pytest.approx(x if x >= 1.0 else x * x, rel=1e-3)
    assert st.velocity[1] == pytest.approx(0.0, abs=1e-9)


def test_acceleration_mode_brakes_to_exactly_zero_within_the_tilt_limit():
    st, _ = _accel_run(Sticks(1.0, 0.0, 0.0, 0.0), 20.0)
    st, out = _accel_run(CENTRE, 10.0, st)
    assert st.velocity == (0.0, 0.0) and st.accel == pytest.approx((0.0, 0.0))
    assert max(math.hypot(*a) for _, a in out) <= math.tan(math.radians(45.0)) * 9.81 + 1e-9
    stopped = next(i for i, (s, _) in enumerate(out) if s.velocity == (0.0, 0.0))
    assert stopped * 0.01 < 3.0  # the brake boost stops a 10 m/s setpoint in under 3 s

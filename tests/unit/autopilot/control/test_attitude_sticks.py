"""STABILIZED's and ACRO's stick laws against formulas written out here (PX4's docs' acro curve, the tilt as
Euler angles and as the body z axis, the throttle curve's three points), and PX4's arming thresholds."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.common.rotations import dcm_from_quat, euler_zyx_from_quat, tilt_angle
from autopilot.control import attitude_sticks as law
from autopilot.control import sticks
from autopilot.control.sticks import AttitudeStickParams, StickParams, Sticks

P = AttitudeStickParams()
TILT = StickParams().tilt_max  # MPC_MAN_TILT_MAX, 35°
unit = st.floats(-1.0, 1.0)
wide = st.floats(-3.0, 3.0)


def acro_curve(x, r, f, g):
    """PX4's docs (Acro mode, multicopter): y = r (f x³ + x (1 − f)) (1 − g) / (1 − g |x|)."""
    return r * (f * x**3 + x * (1 - f)) * (1 - g) / (1 - g * abs(x))


def test_px4_main_defaults():
    assert (P.manthr_min, P.thr_curve) == (0.08, 0)
    assert (P.acro_roll_max, P.acro_pitch_max, P.acro_yaw_max) == (100.0, 100.0, 100.0)
    assert (P.acro_expo, P.acro_expo_y, P.acro_supexpo, P.acro_supexpoy) == (0.0, 0.0, 0.0, 0.0)


@given(x=unit, e=st.floats(0.0, 1.0), g=st.floats(0.0, 0.95))
def test_superexpo_is_the_documented_curve(x, e, g):
    assert law.superexpo(x, e, g) == pytest.approx(acro_curve(x, 1.0, e, g), abs=1e-12)


@given(x=wide, e=st.floats(0.0, 1.0), g=st.floats(0.0, 0.99))
def test_superexpo_is_odd_monotone_and_keeps_the_ends(x, e, g):
    y = law.superexpo(x, e, g)
    assert -1.0 <= y <= 1.0 and law.superexpo(-x, e, g) == pytest.approx(-y, abs=1e-15)
    assert law.superexpo(1.0, e, g) == pytest.approx(1.0) and law.superexpo(5.0, e, g) == pytest.approx(1.0)
    assert law.superexpo(min(1.0, abs(x)) + 1e-3, e, g) >= law.superexpo(min(1.0, abs(x)), e, g) - 1e-12


def test_acro_30_percent_roll_with_px4s_defaults_and_with_v1_15s():
    roll = Sticks(0.0, 0.3, 0.0, 0.0)
    assert math.degrees(law.acro_rates(roll, P)[0]) == pytest.approx(30.0)
    v115 = AttitudeStickParams(acro_roll_max=720.0, acro_pitch_max=720.0, acro_yaw_max=540.0, acro_expo=0.69,
                               acro_expo_y=0.69, acro_supexpo=0.7, acro_supexpoy=0.7)  # fmt: skip
    assert math.degrees(law.acro_rates(roll, v115)[0]) == pytest.approx(acro_curve(0.3, 720.0, 0.69, 0.7))
    assert math.degrees(law.acro_rates(roll, v115)[0]) == pytest.approx(30.5, abs=0.05)


@given(pitch=unit, roll=unit, yaw=unit)
def test_acro_rates_per_axis_with_pitch_forward_nose_down(pitch, roll, yaw):
    p = AttitudeStickParams(acro_roll_max=300.0, acro_pitch_max=200.0, acro_yaw_max=150.0, acro_expo=0.4,
                            acro_expo_y=0.2, acro_supexpo=0.5, acro_supexpoy=0.3)  # fmt: skip
    r = [math.degrees(x) for x in law.acro_rates(Sticks(pitch, roll, 0.0, yaw), p)]
    assert r[0] == pytest.approx(acro_curve(roll, 300.0, 0.4, 0.5), abs=1e-9)
    assert r[1] == pytest.approx(acro_curve(-pitch, 200.0, 0.4, 0.5), abs=1e-9)
    assert r[2] == pytest.approx(acro_curve(yaw, 150.0, 0.2, 0.3), abs=1e-9)


@given(throttle=wide)
def test_acro_thrust_is_the_stick_passed_through(throttle):
    assert law.acro_thrust(Sticks(0.0, 0.0, throttle, 0.0)) == pytest.approx((min(1.0, max(-1.0, throttle)) + 1) / 2)


def test_half_pitch_stick_is_half_mpc_man_tilt_max_nose_down():
    q = law.stabilized_attitude(Sticks(0.5, 0.0, 0.0, 0.0), TILT, 0.7)
    roll, pitch, yaw = np.degrees(euler_zyx_from_quat(q))
    assert (roll, pitch, yaw) == pytest.approx((0.0, -17.5, math.degrees(0.7)), abs=1e-9)
    q = law.stabilized_attitude(Sticks(0.0, -0.4, 0.0, 0.0), TILT, 0.0)
    assert np.degrees(euler_zyx_from_quat(q)) == pytest.approx((-14.0, 0.0, 0.0), abs=1e-9)


@given(pitch=unit, roll=unit, yaw=st.floats(-math.pi, math.pi))
def test_tilt_is_linear_in_the_stick_within_the_circle_and_points_where_the_stick_does(pitch, roll, yaw):
    q = law.stabilized_attitude(Sticks(pitch, roll, 0.0, 0.0), TILT, yaw)
    d = dcm_from_quat(q)
    expected = math.radians(TILT) * min(1.0, math.hypot(pitch, roll))
    assert tilt_angle(d) == pytest.approx(expected, abs=1e-7)
    if expected > 1e-3:
        # the thrust (−body z) leans towards the stick's direction in the heading frame: forward and right
        up_body = (-d[6], -d[7])  # world x and y of −body z (D world-to-body: its third row is body z)
        c, s = math.cos(yaw), math.sin(yaw)
        fwd, right = c * up_body[0] + s * up_body[1], -s * up_body[0] + c * up_body[1]
        off = math.remainder(math.atan2(right, fwd) - math.atan2(roll, pitch), math.tau)
        assert off == pytest.approx(0.0, abs=1e-6)


def test_throttle_curve_through_min_hover_max():
    hover = 0.53
    for curve in (sticks.THR_CURVE_HOVER, sticks.THR_CURVE_HOVER_PARAM):
        p = AttitudeStickParams(thr_curve=curve)
        assert [law.throttle_curve(t, p, hover, False) for t in (-1.0, -0.5, 0.0, 0.5, 1.0)] == pytest.approx(
            [0.08, (0.08 + hover) / 2, hover, (hover + 1.0) / 2, 1.0]
        )
        assert law.throttle_curve(-1.0, p, hover, True) == 0.0  # landed: no minimum
    lin = AttitudeStickParams(thr_curve=sticks.THR_CURVE_LINEAR)
    assert [law.throttle_curve(t, lin, hover, False) for t in (-1.0, 0.0, 1.0)] == pytest.approx([0.08, 0.54, 1.0])
    assert law.throttle_curve(3.0, P, hover, False) == 1.0
    assert law.throttle_curve(-3.0, P, hover, False) == pytest.approx(0.08)
    with pytest.raises(ValueError, match="MPC_THR_CURVE"):
        AttitudeStickParams(thr_curve=3)


@pytest.mark.parametrize(
    ("z", "low", "above"),
    [(0, True, False), (99, True, False), (100, False, False), (500, False, False), (600, False, False),
     (601, False, True)],
)  # fmt: skip
def test_px4s_arming_thresholds_on_the_mavlink_z_axis(z, low, above):
    s = Sticks(0.0, 0.0, z / 1000 * 2 - 1, 0.0)  # MANUAL_CONTROL z in [0, 1000], 500 the centre
    assert law.throttle_low(s) is low and law.throttle_above_centre(s) is above

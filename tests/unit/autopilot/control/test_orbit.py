"""Orbit geometry (autopilot/control/orbit.py): PX4's limits, the direction of a signed radius, the setpoint on
and off the circle, the yaw behaviours."""

import math

import pytest

from autopilot.control import orbit
from autopilot.control.orbit import Orbit, sanitize, setpoint


def test_limits_are_px4s_radius_first_then_centripetal_acceleration():
    assert sanitize(0.2, 1.0, 1000.0) == (1.0, 1.0)  # radius up to 1 m
    assert sanitize(5000.0, 1.0, 1000.0) == (1000.0, 1.0)  # down to MC_ORBIT_RAD_MAX
    r, v = sanitize(100.0, 15.0, 1000.0)
    assert (r, v) == (100.0, 10.0)  # 10 m/s at most
    r, v = sanitize(10.0, -8.0, 1000.0)
    assert r == 10.0 and v == pytest.approx(-math.sqrt(20.0))  # v²/r < 2 m/s²: the speed gives way, sign kept
    assert sanitize(10.0, 4.0, 1000.0) == (10.0, 4.0)  # 1.6 m/s² is fine


@pytest.mark.parametrize("velocity", [2.0, -2.0])
def test_on_the_circle_the_setpoint_turns_with_the_sign_and_pulls_to_the_centre(velocity):
    o = Orbit((0.0, 0.0, -5.0), 10.0, velocity)
    sp = setpoint(o, (0.3, 10.4, -5.0), 0.0)  # east of the centre, 0.4 m outside
    assert sp.on_circle
    n, e, _ = sp.position
    assert math.hypot(n, e) == pytest.approx(10.0)  # the circle's point at the vehicle's bearing
    assert math.atan2(e, n) == pytest.approx(math.atan2(10.4, 0.3))
    # clockwise seen from above: east of the centre means southward (north component < 0)
    assert math.copysign(1.0, -sp.velocity[0]) == math.copysign(1.0, velocity)
    d = math.hypot(0.3, 10.4)
    un, ue = 0.3 / d, 10.4 / d
    assert sp.velocity[0] * -ue + sp.velocity[1] * un == pytest.approx(velocity)  # tangential: the speed
    assert sp.velocity[0] * un + sp.velocity[1] * ue == pytest.approx(10.0 - d)  # radial: PX4's (r - d) back in
    assert sp.acceleration[1] == pytest.approx(-0.4, abs=0.02)  # v²/r towards the centre (west)
    assert sp.yaw == pytest.approx(-math.pi / 2, abs=0.05)  # default: front to the centre


def test_off_the_circle_it_first_flies_to_the_closest_point_facing_the_centre():
    o = Orbit((0.0, 0.0, -5.0), 10.0, 2.0)
    sp = setpoint(o, (-3.0, 0.0, -5.0), 1.0)  # 3 m south of the centre, 7 m inside the circle
    assert not sp.on_circle
    assert sp.position == pytest.approx((-10.0, 0.0, -5.0))
    assert sp.velocity == (0.0, 0.0, 0.0)
    assert sp.yaw == pytest.approx(0.0)  # north, at the centre
    high = setpoint(o, (-10.0, 0.0, -7.0), 0.0)  # on the radius but 2 m too high: not on the circle
    assert not high.on_circle and high.position[2] == -5.0
    at_centre = setpoint(o, (0.0, 0.0, -5.0), math.pi / 2)  # at the centre: out along the heading (east)
    assert at_centre.position == pytest.approx((0.0, 10.0, -5.0))


def test_yaw_behaviours():
    here = (0.0, 10.0, -5.0)  # east of the centre
    for behaviour, want in (
        (orbit.YAW_CENTER, -math.pi / 2),
        (orbit.YAW_INITIAL, 0.7),
        (orbit.YAW_RC, 0.7),
        (orbit.YAW_UNCONTROLLED, 1.3),
        (orbit.YAW_TANGENT, math.pi),
    ):
        o = Orbit((0.0, 0.0, -5.0), 10.0, 2.0, behaviour, initial_heading=0.7)
        assert abs(math.remainder(setpoint(o, here, 1.3).yaw - want, 2 * math.pi)) < 1e-9, behaviour
    ccw = Orbit((0.0, 0.0, -5.0), 10.0, -2.0, orbit.YAW_TANGENT)
    assert setpoint(ccw, here, 0.0).yaw == pytest.approx(0.0)  # counter-clockwise: east of the centre heads north
    assert Orbit((0.0, 0.0, 0.0), 3.0, -1.0).signed_radius == -3.0

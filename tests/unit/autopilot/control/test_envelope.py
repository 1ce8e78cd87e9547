"""PX4's flight envelope as pure math (autopilot/control/envelope.py, position.thrust_attitude_envelope): the tilt
cone for any command, speed capped along a leg with the direction kept, the cross-track error of a straight leg,
the landing and take-off speed profiles."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.common.airframe import Airframe
from autopilot.control import envelope
from autopilot.control.envelope import EnvelopeParams, Limits
from autopilot.control.position import PositionParams, thrust_attitude, thrust_attitude_envelope

AF = Airframe()
ENV = EnvelopeParams()
P = PositionParams()
TILT = math.radians(ENV.tilt_max_deg)
LIMITS = Limits(5.0, ENV.z_v_auto_up, ENV.z_v_auto_dn, TILT, AF.max_collective_thrust)

finite = st.floats(-1e4, 1e4, allow_nan=False)
vec = st.tuples(finite, finite, finite)
small = st.floats(-50.0, 50.0, allow_nan=False)


def _fly(r_bar, v_ff, position, velocity, previous=(0.0, 0.0, 0.0), limits=LIMITS, leg=None, dt=0.01):
    return thrust_attitude_envelope(
        P, ENV, limits, AF.mass, AF.gravity, r_bar, v_ff, position, velocity, 0.3, previous, dt, leg
    )


@settings(max_examples=400, deadline=None)
@given(
    r_bar=vec,
    v_ff=st.tuples(small, small, small),
    position=vec,
    velocity=st.tuples(small, small, small),
    previous=st.tuples(small, small, small),
    tilt_deg=st.floats(20.0, 89.0),
)
def test_tilt_never_leaves_the_cone_for_any_command(r_bar, v_ff, position, velocity, previous, tilt_deg):
    limits = LIMITS._replace(tilt=math.radians(tilt_deg))
    out = _fly(r_bar, v_ff, position, velocity, previous, limits)
    assert out.command.tilt <= limits.tilt + 1e-9, math.degrees(out.command.tilt)
    assert out.command.thrust <= max(limits.thrust, P.vertical_force_max) + 1e-9
    assert all(math.isfinite(x) for x in out.velocity_setpoint)


def test_the_paper_law_clips_each_axis_and_leaves_the_cone():
    """The control the envelope replaces: 100 m off diagonally, the paper's per-axis clip tilts beyond 30° on
    both axes together (40° in all), the envelope's cone stops at MPC_TILTMAX_AIR and keeps the direction."""
    paper = thrust_attitude(
        P, AF.mass, AF.gravity, (100.0, 100.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0
    )
    assert math.degrees(paper.tilt) > 38.0
    limits = LIMITS._replace(tilt=math.radians(30.0))
    moving_away = (-8.0, -8.0, 0.0)  # asks for more than the cone allows
    out = _fly((100.0, 100.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), moving_away, (3.5, 3.5, 0.0), limits)
    assert math.degrees(out.command.tilt) == pytest.approx(30.0, abs=1e-6)
    d = out.command.D_bar  # body z in world components is the third row: the thrust leans along (1, 1)
    assert d[6] == pytest.approx(d[7], abs=1e-9)


@given(
    error=st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)),
    limit=st.floats(0.1, 20.0),
    heading=st.floats(-math.pi, math.pi),
)
def test_speed_is_capped_along_the_line_and_the_line_comes_first(error, limit, heading):
    d = (math.cos(heading), math.sin(heading))
    vx, vy = envelope.horizontal_velocity(error, 0.3, limit, d)
    assert math.hypot(vx, vy) <= limit * (1 + 1e-9)
    along = error[0] * d[0] + error[1] * d[1]
    cross = (error[0] - along * d[0], error[1] - along * d[1])
    c = 0.3 * math.hypot(*cross)
    # the velocity's cross-track part points back to the line, as fast as the limit allows (where the cross-track
    # direction is numerically meaningful: more than 1e-6 of the error)
    if math.hypot(*cross) > 1e-6 * max(1.0, math.hypot(*error)):
        vc = (vx * cross[0] + vy * cross[1]) / math.hypot(*cross)
        assert vc == pytest.approx(min(c, limit), rel=1e-6, abs=1e-9)


def test_far_along_a_leg_the_whole_speed_goes_along_it():
    v = envelope.horizontal_velocity((100.0, 0.0), 0.3, 5.0, (1.0, 0.0))
    assert v == pytest.approx((5.0, 0.0))
    free = envelope.horizontal_velocity((100.0, 30.0), 0.3, 5.0)  # no leg: straight to the target
    assert math.hypot(*free) == pytest.approx(5.0) and free[1] / free[0] == pytest.approx(0.3)


def test_cross_track_error_of_a_straight_leg():
    start, end = (0.0, 0.0, -50.0), (100.0, 100.0, -50.0)
    assert envelope.cross_track(start, end, (50.0, 50.0, -50.0)) == pytest.approx(0.0)
    assert envelope.cross_track(start, end, (0.0, 10.0, -40.0)) == pytest.approx(10.0 / math.sqrt(2.0))
    assert envelope.cross_track(start, end, (200.0, 200.0, 0.0)) == pytest.approx(0.0)


def test_a_leg_flown_by_the_pure_law_stays_on_the_line():
    """A point mass with the cascade (v_sp → a = K4 (v_sp − v)) flying a 100 m diagonal leg from 3 m off the line
    returns to it and keeps to it: the cross-track error only shrinks, the speed never exceeds MPC_XY_CRUISE."""
    start, end = (0.0, 0.0, -50.0), (100.0, 60.0, -50.0)
    pos, vel, v_sp = [1.5, -2.6, -50.0], [0.0, 0.0, 0.0], (0.0, 0.0, 0.0)
    dt, worst = 0.01, []
    for _ in range(6000):
        out = _fly(end, (0.0, 0.0, 0.0), tuple(pos), tuple(vel), v_sp, leg=start, dt=dt)
        v_sp = out.velocity_setpoint
        a = [P.K4[i] * (v_sp[i] - vel[i]) for i in range(3)]
        for i in range(3):
            vel[i] += a[i] * dt
            pos[i] += vel[i] * dt
        worst.append((envelope.cross_track(start, end, tuple(pos)), math.hypot(vel[0], vel[1])))
    assert max(s for _, s in worst) <= 5.0 + 1e-6
    assert max(c for c, _ in worst[1000:]) < 0.2, "back on the line within 10 s"
    assert math.dist(pos, end) < 0.5


def test_velocity_setpoint_changes_at_most_at_the_acceleration_limits():
    out = _fly((100.0, 0.0, -20.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), dt=0.1)
    vx, _, vz = out.velocity_setpoint
    assert vx == pytest.approx(ENV.acc_hor * 0.1)
    assert vz == pytest.approx(-ENV.acc_up_max * 0.1)


@pytest.mark.parametrize(
    ("height", "speed"),
    [(50.0, 1.5), (10.0, 1.5), (7.5, 1.1), (5.0, 0.7), (2.0, 0.7), (0.0, 0.7)],
)
def test_landing_speed_profile_is_pxs_gradual_between_alt2_and_alt1(height, speed):
    assert envelope.landing_speed(height, ENV, 0.7) == pytest.approx(speed)


def test_landing_descent_time_from_50_m_follows_the_profile():
    """∫ dh / v(h) from 50 m: 40 m at 1.5 m/s, the blend 10→5 m, 5 m at 0.7 m/s: 37.1 s, where a constant
    MPC_LAND_SPEED takes 71.4 s."""
    dh, t, h = 0.001, 0.0, 50.0
    while h > 0.0:
        t += dh / envelope.landing_speed(h, ENV, 0.7)
        h -= dh
    blend = 5.0 / (1.5 - 0.7) * math.log(1.5 / 0.7)
    assert t == pytest.approx(40.0 / 1.5 + blend + 5.0 / 0.7, rel=1e-3)
    assert t < 50.0 / 0.7 * 0.55


def test_take_off_climbs_at_mpc_tko_speed_up_to_land_alt1():
    assert envelope.takeoff_speed(2.0, ENV) == ENV.tko_speed == 1.5
    assert envelope.takeoff_speed(10.5, ENV) == ENV.z_v_auto_up


def test_envelope_refuses_what_px4_cannot_fly():
    with pytest.raises(ValueError):
        EnvelopeParams(tilt_max_deg=90.0)
    with pytest.raises(ValueError):
        EnvelopeParams(land_alt1=4.0, land_alt2=5.0)

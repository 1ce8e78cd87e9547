"""Follow-target geometry (autopilot/control/follow.py): the estimate, the follow position behind the target's
course, the rate limit around the target, the altitude modes."""

import math

import pytest

from autopilot.control.follow import ALT_3D, FollowParams, FollowState, TargetEstimate, fuse, setpoint, start


def test_the_estimate_blends_by_responsiveness_and_extrapolates():
    e = fuse(None, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.0, 0.1)
    assert e.at(2.0) == (2.0, 0.0, 0.0)
    e2 = fuse(e, (3.0, 0.0, 0.0), (1.0, 0.0, 0.0), 2.0, 0.1)  # measured 1 m ahead of the prediction
    assert e2.position[0] == pytest.approx(2.0 + 0.9)
    slow = fuse(e, (3.0, 0.0, 0.0), (1.0, 0.0, 0.0), 2.0, 0.8)
    assert slow.position[0] == pytest.approx(2.0 + 0.2)  # higher FLW_TGT_RS: less responsive
    no_vel = fuse(fuse(None, (0.0, 0.0, 0.0), None, 0.0, 0.0), (0.0, 4.0, 0.0), None, 2.0, 0.0)
    assert no_vel.velocity == pytest.approx((0.0, 2.0, 0.0))  # from the positions when the message has none


def test_a_repeated_message_or_a_bunched_one_does_not_stop_the_estimated_target():
    """Position-only targets at 2 m/s north, 1 Hz: MAVSDK's re-send of the last location half a second later and a
    message 20 ms after the previous one leave the velocity at the target's."""
    e = fuse(None, (0.0, 0.0, 0.0), None, 0.0, 0.1)
    e = fuse(e, (2.0, 0.0, 0.0), None, 1.0, 0.1)
    e = fuse(e, (4.0, 0.0, 0.0), None, 2.0, 0.1)
    assert e.velocity[0] == pytest.approx(2.0, abs=0.2)
    again = fuse(e, (4.0, 0.0, 0.0), None, 2.5, 0.1)  # the same message once more
    assert again == e and again.at(3.0)[0] == pytest.approx(6.0, abs=0.2)
    bunched = fuse(e, (4.05, 0.0, 0.0), None, 2.02, 0.1)
    assert bunched.velocity == e.velocity and bunched.t == 2.02
    later = fuse(bunched, (6.0, 0.0, 0.0), None, 3.0, 0.1)
    assert later.velocity[0] == pytest.approx(2.0, abs=0.2)


def test_it_stands_behind_the_target_at_the_follow_distance_and_height():
    p = FollowParams()
    est = TargetEstimate((0.0, 0.0, 0.0), (0.0, 2.0, 0.0), 0.0)  # heading east at 2 m/s
    s = FollowState(-math.pi / 2, math.pi / 2)  # already west of it (bearing target → vehicle)
    sp = setpoint(p, est, 0.0, 0.01, (0.0, -8.0, -8.0), 0.0, -2.5, 0.0, s)
    assert sp.position == pytest.approx((0.0, -8.0, -8.0), abs=1e-9)  # 8 m behind, 8 m above home
    assert sp.velocity == (0.0, 2.0, 0.0)  # the target's velocity as feed-forward
    assert sp.yaw == pytest.approx(math.pi / 2)  # facing it
    side = setpoint(FollowParams(angle=90.0), est, 0.0, 100.0, (0.0, -8.0, -8.0), 0.0, -2.5, 0.0, s)
    assert side.position == pytest.approx((-8.0, 0.0, -8.0), abs=1e-9)  # 90: on the target's right (south)


def test_the_angle_around_the_target_turns_at_most_max_velocity_over_distance():
    p = FollowParams(distance=8.0, max_velocity=4.0)
    est = TargetEstimate((0.0, 0.0, -8.0), (2.0, 0.0, 0.0), 0.0)  # heading north: behind is south (angle pi)
    s = FollowState(math.pi / 2, 0.0)  # east of it
    sp = setpoint(p, est, 0.0, 0.1, (0.0, 8.0, -8.0), 0.0, -8.0, 0.0, s)
    assert sp.state.orbit_angle == pytest.approx(math.pi / 2 + 0.5 * 0.1)  # 4 / 8 rad/s for 0.1 s


def test_altitude_first_and_the_3d_mode():
    p = FollowParams()
    est = TargetEstimate((0.0, 0.0, -1.0), (0.0, 0.0, 0.0), 0.0)
    s = start(est, 0.0, (-8.0, 0.0, -2.5), p)
    low = setpoint(p, est, 0.0, 0.01, (-5.0, 1.0, -2.5), 0.0, -2.5, 0.0, s)
    assert low.position == (-5.0, 1.0, -8.0)  # 5.5 m below the follow height: climb first, hold horizontally
    assert setpoint(FollowParams(altitude_mode=ALT_3D), est, 0.0, 0.01, (-8.0, 0.0, -9.0), 0.0, -2.5, 0.0, s).position[
        2
    ] == pytest.approx(-9.0)
    high = setpoint(p, est, 0.0, 0.01, (-8.0, 0.0, -20.0), 0.0, -20.0, 0.0, s)
    assert high.position[2] == -20.0  # 2D: an entry above the follow height is kept

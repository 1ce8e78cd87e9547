"""ORBIT and FOLLOW_TARGET flown in-process on the real plant: the radius held and the speed over a lap, a changed
orbit, the refusals on the ground, a moving target followed and a lost one held."""

import math

import pytest

from autopilot.common.modes import Mode
from autopilot.control.sticks import CENTRED, Sticks
from tests.support.harness import Harness


def _airborne(h: Harness) -> None:
    h.fc.arm()
    h.fc.set_mode(Mode.TAKEOFF)
    h.run_until(lambda: h.fc.mode is Mode.HOLD, 30.0)


def _lap(h: Harness, center, seconds: float):
    """Radial errors, speeds and the swept bearing (rad, signed: > 0 clockwise) over ``seconds`` of flight."""
    errs, speeds, swept = [], [], 0.0
    last = None
    for _ in range(round(seconds / 0.1)):
        h.step(0.1)
        n, e, _ = h.sim.state.position
        errs.append(math.hypot(n - center[0], e - center[1]))
        speeds.append(math.hypot(*h.sim.state.velocity[:2]))
        b = math.atan2(e - center[1], n - center[0])
        if last is not None:
            swept += math.remainder(b - last, 2 * math.pi)
        last = b
    return errs, speeds, swept


def test_orbit_holds_radius_and_speed_over_a_lap_in_the_commanded_direction():
    h = Harness()
    _airborne(h)
    c = h.sim.state.position
    assert h.fc.start_orbit((c[0], c[1]), math.nan, 5.0, 2.0, math.nan) == (True, "orbit")
    assert h.fc.mode is Mode.ORBIT
    h.run_until(
        lambda: abs(math.hypot(h.sim.state.position[0] - c[0], h.sim.state.position[1] - c[1]) - 5.0) < 0.5, 30.0
    )
    h.step(5.0)  # settle on the circle
    lap = 2 * math.pi * 5.0 / 2.0
    radii, speeds, swept = _lap(h, c, lap)
    assert max(abs(r - 5.0) for r in radii) < 0.3
    assert abs(sum(speeds) / len(speeds) - 2.0) < 0.15
    assert swept > 0.9 * 2 * math.pi  # a full lap, clockwise
    assert abs(h.sim.state.position[2] - c[2]) < 0.3  # at the altitude it started at


def test_a_second_orbit_command_changes_the_orbit_and_the_sign_turns_it_round():
    h = Harness()
    _airborne(h)
    c = h.sim.state.position
    h.fc.start_orbit((c[0], c[1]), math.nan, 4.0, 1.5, math.nan)
    h.step(15.0)
    ok, text = h.fc.start_orbit(None, math.nan, -3.0, math.nan, math.nan)  # same centre, 3 m, counter-clockwise
    assert ok and h.fc.orbit is not None
    assert (h.fc.orbit.radius, h.fc.orbit.velocity) == (3.0, -1.5)
    h.step(10.0)
    radii, _, swept = _lap(h, c, 8.0)
    assert max(abs(r - 3.0) for r in radii) < 0.3
    assert swept < -2.0  # now counter-clockwise
    ok, text = h.fc.start_orbit(None, math.nan, 0.5, 9.0, math.nan)
    assert ok and text == "orbit: radius 1 m, speed 1.41 m/s (limits)"  # PX4 clips both and says so here


def test_orbit_and_follow_are_refused_on_the_ground():
    h = Harness()
    assert h.fc.start_orbit(None, math.nan, 5.0, 2.0, math.nan) == (False, "orbit refused: not flying")
    h.fc.arm()
    assert h.fc.set_mode(Mode.ORBIT) == (False, "orbit refused: not flying")
    assert h.fc.set_mode(Mode.FOLLOW_TARGET) == (False, "follow target refused: not flying")
    assert h.fc.mode is Mode.HOLD


def test_follow_target_trails_a_moving_target_and_holds_when_it_is_lost():
    h = Harness()
    _airborne(h)
    target = [0.0, 0.0, 0.0]
    h.fc.follow_target(tuple(target), (1.0, 0.0, 0.0))
    assert h.fc.set_mode(Mode.FOLLOW_TARGET)[0]
    for _ in range(60):  # 60 s: the target walks north at 1 m/s, one message a second
        for _ in range(10):
            h.step(0.1)
            target[0] += 0.1
        h.fc.follow_target(tuple(target), (1.0, 0.0, 0.0))
    n, e, d = h.sim.state.position
    assert abs(-d - 8.0) < 0.5  # FLW_TGT_HT above home
    assert abs(math.hypot(n - target[0], e - target[1]) - 8.0) < 1.0  # FLW_TGT_DST from it
    assert target[0] - n > 7.0  # behind it (FLW_TGT_FA 180)
    assert abs(h.sim.state.velocity[0] - 1.0) < 0.2  # keeping up
    h.fc.follow_target(None, None)  # lost
    h.step(0.1)
    here = h.sim.state.position
    h.step(10.0)
    assert h.fc.mode is Mode.FOLLOW_TARGET
    assert math.hypot(h.sim.state.position[0] - here[0], h.sim.state.position[1] - here[1]) < 1.5  # holds


def test_set_mode_orbit_circles_one_metre_around_the_vehicle_with_the_parameter_yaw_mode():
    from dataclasses import replace

    from autopilot.control.orbit import YAW_TANGENT

    h = Harness()
    _airborne(h)
    h.fc.config = replace(
        h.fc.config, commander=replace(h.com.p, orbit=replace(h.com.p.orbit, yaw_mode=YAW_TANGENT))
    )  # MC_ORBIT_YAW_MOD 3
    c = h.sim.state.position
    assert h.fc.set_mode(Mode.ORBIT) == (True, "mode ORBIT")
    o = h.fc.orbit
    assert o is not None and (o.radius, o.velocity, o.yaw_behaviour) == (1.0, 1.0, YAW_TANGENT)
    assert o.center == pytest.approx(c, abs=0.01)  # where the vehicle was
    h.step(15.0)
    radii, _, swept = _lap(h, c, 6.3)  # one lap of 1 m at 1 m/s
    # a steady circle round the vehicle's old position; at 1 rad/s the loops' lag widens it to about 1.4 m
    assert max(radii) - min(radii) < 0.1 and abs(sum(radii) / len(radii) - 1.0) < 0.5 and swept > 2 * math.pi


def _follow_with_sticks(h: Harness, sticks: Sticks, seconds: float) -> None:
    """A stationary target at home, one message a second, the sticks held for ``seconds``."""
    for _ in range(round(seconds / 0.1)):
        h.fc.set_manual_control(sticks)
        h.step(0.1)
        if round(h.fc.time * 10) % 10 == 0:
            h.fc.follow_target((0.0, 0.0, 0.0), None)


def test_follow_target_sticks_adjust_height_distance_and_angle_as_px4():
    """FlightTaskAutoFollowTarget: full throttle raises the follow height 1.5 m/s, full pitch widens the distance
    2 m/s, full right roll turns the follow angle clockwise at min(1.5 rad/s, FLW_TGT_MAX_VEL / distance)."""
    h = Harness()
    _airborne(h)
    h.fc.follow_target((0.0, 0.0, 0.0), None)
    assert h.fc.set_mode(Mode.FOLLOW_TARGET)[0]
    _follow_with_sticks(h, CENTRED, 15.0)  # out to FLW_TGT_DST (8 m), at FLW_TGT_HT (8 m)

    def where():
        n, e, d = h.sim.state.position
        return -d, math.hypot(n, e), math.atan2(e, n)

    height0, dist0, angle0 = where()
    assert height0 == pytest.approx(8.0, abs=0.3) and dist0 == pytest.approx(8.0, abs=0.5)
    _follow_with_sticks(h, Sticks(0.0, 0.0, 1.0, 0.0), 3.0)
    _follow_with_sticks(h, CENTRED, 3.0)
    height1, _, _ = where()
    assert 2.25 < height1 - height0 <= 4.6  # 1.5 m/s for 3 s at most
    _follow_with_sticks(h, Sticks(1.0, 0.0, 0.0, 0.0), 3.0)
    _follow_with_sticks(h, CENTRED, 3.0)
    _, dist1, _ = where()
    assert 1.5 < dist1 - dist0 <= 6.1
    _follow_with_sticks(h, Sticks(0.0, 1.0, 0.0, 0.0), 3.0)
    _follow_with_sticks(h, CENTRED, 3.0)
    _, dist2, angle1 = where()
    rate = min(1.5, 5.0 / dist2)  # FLW_TGT_MAX_VEL 5 m/s
    assert 0.5 * rate * 3.0 < math.remainder(angle1 - angle0, 2 * math.pi) <= 1.5 * 3.0  # PX4's check, and its cap
    tuning = h.fc.commander.task.tuning
    _follow_with_sticks(h, CENTRED, 10.0)
    assert h.fc.commander.task.tuning == tuning  # centred sticks keep the adjusted setting
    assert where()[0] == pytest.approx(8.0 + tuning.height, abs=0.3)

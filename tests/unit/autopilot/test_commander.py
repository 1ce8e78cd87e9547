"""Arming, flight modes, landed state and auto-disarm, flown in-process on the real plant."""

import math

import pytest

from autopilot.common.modes import LandedState, Mode
from tests.support.harness import Harness


def test_armed_on_the_ground_idles_until_told_to_fly():
    h = Harness()
    assert h.com.landed is LandedState.ON_GROUND and not h.fc.armed
    ok, _ = h.fc.arm()
    assert ok and h.fc.armed and h.fc.mode is Mode.HOLD
    h.step(2.0)
    assert h.altitude == 0.0  # idling rotors do not lift it
    assert 0.0 < h.last_motors[0] < 0.2  # spinning at idle
    assert h.com.landed is LandedState.ON_GROUND


def test_takeoff_hold_land_and_auto_disarm():
    h = Harness()
    h.fc.arm()
    assert h.fc.set_mode(Mode.TAKEOFF)[0]
    h.run_until(lambda: h.fc.mode is Mode.HOLD, 20.0)
    assert abs(h.altitude - h.com.p.takeoff_altitude) < 0.3
    assert h.com.landed is LandedState.IN_AIR
    assert "takeoff complete" in h.events
    ok, why = h.fc.disarm()
    assert not ok and "in the air" in why  # a plain disarm is refused in flight
    h.step(3.0)
    assert abs(h.altitude - h.com.p.takeoff_altitude) < 0.1  # hold keeps it there
    assert h.fc.set_mode(Mode.LAND)[0]
    h.step(0.5)
    assert h.com.landed is LandedState.LANDING
    h.run_until(lambda: not h.fc.armed, 15.0)
    assert h.altitude == 0.0 and h.com.landed is LandedState.ON_GROUND
    assert "landed" in h.events and "disarmed after landing" in h.events
    assert h.last_motors == (0.0,) * 4


def test_rtl_climbs_returns_home_and_lands():
    h = Harness(waypoints=((6.0, -4.0, 3.0, 0.0),))
    h.fc.arm()
    h.fc.set_mode(Mode.MISSION)
    h.run_until(lambda: h.fc.guidance.finished, 30.0)
    h.step(3.0)
    assert h.fc.set_mode(Mode.RTL)[0]
    peak = 0.0
    t0 = h.fc.time
    while h.fc.armed and h.fc.time - t0 < 60.0:
        h.step(0.1)
        peak = max(peak, h.altitude)
    assert not h.fc.armed, "did not land and disarm"
    n, e, _ = h.sim.state.position
    assert math.hypot(n, e) < 0.5  # home
    assert peak > h.com.p.rtl_altitude - 0.5  # climbed to the return altitude first


def test_arming_is_refused_in_the_air_and_mission_without_waypoints():
    h = Harness(waypoints=())
    assert h.fc.set_mode(Mode.MISSION) == (False, "mission mode refused: no mission")
    h.fc.arm()
    h.fc.set_mode(Mode.TAKEOFF)
    h.run_until(lambda: h.fc.mode is Mode.HOLD, 20.0)
    h.fc.disarm(force=True)  # kill in flight: it falls
    assert not h.fc.armed
    h.step(0.3)
    ok, why = h.fc.arm()
    assert not ok and "not on the ground" in why


@pytest.mark.parametrize("mode", list(Mode))
def test_px4_custom_mode_round_trip(mode):
    assert Mode.from_custom_mode(mode.custom_mode) is mode


def test_clearing_the_mission_in_flight_holds_where_the_vehicle_is():
    h = Harness(waypoints=((0.0, 0.0, 2.0, 0.0), (0.0, 30.0, 2.0, 0.0)))
    h.fc.arm()
    h.fc.set_mode(Mode.MISSION)
    h.run_until(lambda: h.sim.state.position[0] > 6.0, 40.0)  # on the way north to the far waypoint
    h.fc.load_mission(())
    assert h.fc.mode is Mode.HOLD
    here = h.sim.state.position
    h.step(8.0)
    n, e, _ = h.sim.state.position
    assert math.hypot(n - here[0], e - here[1]) < 3.0  # held near where it was, not flown back to the start
    assert n > 5.0


def _land_mission():
    from autopilot.control.guidance import INTERNAL_SEQ, LAND, Waypoint

    over = (3.0, 0.0, -2.0)
    return (
        Waypoint((0.0, 0.0, -2.0), math.nan, seq=0),
        Waypoint(over, math.nan, seq=INTERNAL_SEQ),
        Waypoint(over, math.nan, kind=LAND, seq=1),
    )


def test_mission_land_item_is_flown_in_mission_mode_and_reached_on_touchdown_then_flown_again():
    h = Harness()
    h.fc.load_mission(_land_mission())
    h.fc.arm()
    assert h.fc.set_mode(Mode.MISSION)[0]
    h.run_until(lambda: 0 in h.reached, 30.0)
    h.run_until(lambda: h.com.landed is LandedState.LANDING, 30.0)
    assert h.fc.mode is Mode.MISSION and 1 not in h.reached  # descending: the LAND item is not done yet
    h.run_until(lambda: 1 in h.reached, 30.0)
    assert h.altitude < 0.05 and h.fc.mode is Mode.MISSION and h.com.guidance.finished
    h.run_until(lambda: not h.fc.armed, 10.0)
    # flown and landed: arming and MISSION again fly it from the first item (PX4 does the same)
    h.reached.clear()
    h.fc.arm()
    assert h.fc.set_mode(Mode.MISSION)[0]
    h.run_until(lambda: h.altitude > 1.5, 20.0)
    h.run_until(lambda: h.reached[-1:] == [1], 60.0)
    assert h.reached == [0, 1]


def test_auto_disarm_after_touchdown_whatever_the_mode():
    h = Harness()
    h.fc.load_mission(_land_mission())
    h.fc.arm()
    h.fc.set_mode(Mode.MISSION)
    h.run_until(lambda: 1 in h.reached, 60.0)
    assert h.fc.set_mode(Mode.HOLD)[0]  # a ground station switches to HOLD on the ground before the disarm
    h.run_until(lambda: not h.fc.armed, 10.0)
    assert "disarmed after landing" in h.events


def test_a_land_item_on_the_ground_is_done_at_once():
    from autopilot.control.guidance import LAND, Waypoint

    h = Harness()
    h.fc.load_mission((Waypoint((0.0, 0.0, 0.0), math.nan, kind=LAND, seq=0),))
    h.fc.arm()
    h.fc.set_mode(Mode.MISSION)
    h.step(0.5)
    assert h.reached == [0] and h.com.guidance.finished and h.altitude < 0.01

"""Geofence enforcement and RTL to rally points, flown in-process on the lockstep simulation: each GF_ACTION's
reaction and report when a mission leaves the fence, PX4's home cylinder, the arming check, the closest safe
point of RTL."""

import math
from dataclasses import replace

import pytest

from autopilot import config
from autopilot.commander import SEVERITY_CRITICAL
from autopilot.common.fence import Circle, Geofence, Polygon, inside
from autopilot.common.modes import Mode
from autopilot.failsafe import FenceCheck
from autopilot.geofence import (
    GF_HOLD,
    GF_LAND,
    GF_NONE,
    GF_RETURN,
    GF_TERMINATE,
    GF_WARN,
    GeofenceParams,
    breach,
    clearance,
)
from autopilot.modes.rtl import rtl_destination
from tests.support.harness import Harness

CIRCLE10 = Geofence(circles=(Circle(True, (0.0, 0.0), 10.0),))


class FenceHarness(Harness):
    def __init__(self, action, fence=CIRCLE10, waypoints=((0.0, 20.0, 3.0, 0.0),), profile=None, delay=0.0, **gf):
        """``waypoints`` ENU; ``delay`` COM_FAIL_ACT_T; ``gf`` the other geofence parameters."""
        configure = None if profile is None else (lambda cfg: config.apply_profile(cfg, {}, profile))
        super().__init__(waypoints=waypoints, configure=configure, duration=300.0)
        self.fc.config = replace(
            self.fc.config,
            geofence=GeofenceParams(action=action, **gf),
            failsafe=replace(self.fc.config.failsafe, action_delay=delay),
        )
        self.fc.load_geofence(fence)

    def said(self, text):
        return any(text in t for _, t in self.alerts)

    @property
    def north(self):
        return self.sim.state.position[0]


def _fly_mission(h, seconds=25.0):
    assert h.fc.arm()[0]
    assert h.fc.set_mode(Mode.MISSION)[0]
    h.step(seconds)


def test_the_watch_reacts_once_per_breach_and_again_after_coming_back():
    w = FenceCheck(lambda: GeofenceParams(action=GF_RETURN))
    w.fence = CIRCLE10
    assert w.update(True, Mode.MISSION, (5.0, 0.0, -3.0)) == []
    first = w.update(True, Mode.MISSION, (10.5, 0.0, -3.0))
    assert [r.mode for r in first] == [None, Mode.RTL] and first[0].text == "Geofence violated"
    assert first[1].text == "Failsafe activated: geofence violated, returning"
    assert first[1].severity == SEVERITY_CRITICAL
    assert w.update(True, Mode.RTL, (11.0, 0.0, -3.0)) == []  # still out: no repeat
    assert w.update(True, Mode.RTL, (9.0, 0.0, -3.0)) == []
    assert w.update(True, Mode.RTL, (10.5, 0.0, -3.0)) == []  # 1 m inside is not clear of the line: the same breach
    assert w.update(True, Mode.RTL, (7.0, 0.0, -3.0)) == []  # 3 m inside: the next one counts
    assert len(w.update(True, Mode.MISSION, (12.0, 0.0, -3.0))) == 2  # a new breach
    assert w.update(False, Mode.HOLD, (50.0, 0.0, 0.0)) == []  # disarmed: nothing is enforced


def test_breach_reasons_with_px4s_texts():
    p = GeofenceParams(max_hor_dist=30.0, max_ver_dist=20.0)
    assert breach(Geofence(), p, (10.0, 10.0, -10.0)) is None
    assert breach(Geofence(), p, (31.6, 0.0, -1.0)) == "Geofence exceeded max horizontal distance by 2 m"
    assert breach(Geofence(), p, (0.0, 0.0, -22.0)) == "Geofence exceeded max vertical distance by 2 m"
    assert len(breach(Geofence(), p, (130.0, 0.0, -1.0))) <= 50  # one STATUSTEXT, not cut
    assert breach(CIRCLE10, GeofenceParams(), (0.0, 11.0, 0.0)) == "Geofence violated"
    excl = Geofence(polygons=(Polygon(False, ((5.0, 5.0), (5.0, -5.0), (-5.0, -5.0), (-5.0, 5.0))),))
    assert breach(excl, GeofenceParams(), (0.0, 0.0, 0.0)) == "Geofence violated"


@pytest.mark.parametrize("action", [GF_WARN, GF_HOLD, GF_RETURN, GF_TERMINATE, GF_LAND])
def test_every_report_fits_one_statustext(action):
    w = FenceCheck(lambda: GeofenceParams(action=action))
    w.fence = CIRCLE10
    reactions = w.update(True, Mode.MISSION, (20.0, 0.0, -3.0))
    assert reactions and all(len(r.text) <= 50 for r in reactions)  # cut beyond 50, the client would miss the end


def test_gf_action_none_flies_on_silently():
    h = FenceHarness(GF_NONE)
    _fly_mission(h)
    assert h.north > 19.0 and h.fc.mode is Mode.MISSION and not h.said("Geofence")


def test_gf_action_warning_reports_and_flies_on():
    h = FenceHarness(GF_WARN)
    _fly_mission(h)
    assert h.north > 19.0 and h.fc.mode is Mode.MISSION
    assert (SEVERITY_CRITICAL, "Geofence violated") in h.alerts and not h.said("Failsafe")


def test_gf_action_hold_stops_at_the_fence():
    h = FenceHarness(GF_HOLD)
    _fly_mission(h)
    assert h.fc.mode is Mode.HOLD and h.fc.armed
    assert 10.0 < h.north < 12.5  # stopped just past the boundary, from cruise speed
    assert h.said("Geofence violated") and h.said("Failsafe activated: geofence violated, holding")


def test_gf_action_return_flies_home_and_lands():
    h = FenceHarness(GF_RETURN)
    _fly_mission(h, 5.0)
    h.run_until(lambda: not h.fc.armed, 60.0)
    n, e, _ = h.sim.state.position
    assert math.hypot(n, e) < 0.6 and h.said("geofence violated, returning") and "home reached, landing" in h.events


def test_gf_action_land_lands_where_it_is():
    h = FenceHarness(GF_LAND)
    _fly_mission(h, 5.0)
    h.run_until(lambda: not h.fc.armed, 60.0)
    assert 10.0 < h.north < 12.5 and h.altitude == 0.0 and h.said("geofence violated, landing")


def test_gf_action_terminate_stops_the_motors():
    h = FenceHarness(GF_TERMINATE)
    _fly_mission(h, 8.0)
    assert not h.fc.armed and h.last_motors == (0.0,) * 4
    assert h.said("geofence violated, terminating")
    h.step(3.0)
    assert h.altitude == 0.0  # it fell


def test_px4s_home_cylinder_without_an_uploaded_fence():
    h = FenceHarness(GF_HOLD, fence=Geofence(), max_hor_dist=6.0)
    _fly_mission(h)
    assert h.fc.mode is Mode.HOLD and 6.0 < h.north < 8.5
    assert h.said("Geofence exceeded max horizontal distance by")
    v = FenceHarness(GF_HOLD, fence=Geofence(), waypoints=((0.0, 0.0, 6.0, 0.0),), max_ver_dist=3.0)
    _fly_mission(v, 15.0)
    assert v.fc.mode is Mode.HOLD and 3.0 < v.altitude < 4.5 and v.said("max vertical distance")


def test_arming_outside_the_fence_is_refused_unless_the_action_is_none():
    outside = Geofence(circles=(Circle(True, (50.0, 0.0), 10.0),))
    h = FenceHarness(GF_WARN, fence=outside)
    ok, why = h.fc.arm()
    assert not ok and why == "arming refused: vehicle outside geofence"
    h.fc.config = replace(h.fc.config, geofence=GeofenceParams(action=GF_NONE))
    assert h.fc.arm()[0]


def test_rtl_destination_is_the_closest_of_home_and_the_rally_points():
    rally = ((30.0, 0.0, -10.0), (0.0, -40.0, -10.0))
    assert rtl_destination((25.0, 0.0, -5.0), rally) == ((30.0, 0.0), True)
    assert rtl_destination((5.0, -5.0, -5.0), rally) == ((0.0, 0.0), False)
    assert rtl_destination((5.0, -5.0, -5.0), rally, rtl_type=6) == ((0.0, 0.0), False)


@pytest.mark.parametrize("rtl_type", [1, 5])
def test_rtl_types_1_and_5_go_to_a_rally_point_even_when_home_is_closer(rtl_type):
    rally = ((30.0, 0.0, -10.0), (0.0, -40.0, -10.0))
    assert rtl_destination((5.0, -5.0, -5.0), rally, rtl_type) == ((30.0, 0.0), True)
    assert rtl_destination((5.0, -5.0, -5.0), (), rtl_type) == ((0.0, 0.0), False)  # none: home
    assert rtl_destination((1.0, -35.0, -5.0), rally) == ((0.0, -40.0), True)
    assert rtl_destination((25.0, 0.0, -5.0), ()) == ((0.0, 0.0), False)


NEAR_RALLY = (((26.0, 4.0, -10.0),), (26.0, 4.0))
FAR_RALLY = (((-30.0, 0.0, -10.0),), (0.0, 0.0))  # farther than home: home it is


@pytest.mark.parametrize(("rally", "landing"), [NEAR_RALLY, FAR_RALLY])
def test_rtl_lands_at_the_closest_rally_point_when_it_is_nearer_than_home(rally, landing):
    h = Harness(waypoints=((0.0, 20.0, 3.0, 0.0),))  # ENU: 20 m north
    h.fc.load_rally_points(rally)
    h.fc.arm()
    h.fc.set_mode(Mode.MISSION)
    h.run_until(lambda: h.fc.guidance.finished, 30.0)
    assert h.fc.set_mode(Mode.RTL)[0]
    h.run_until(lambda: not h.fc.armed, 90.0)
    n, e, _ = h.sim.state.position
    assert math.hypot(n - landing[0], e - landing[1]) < 0.6 and h.altitude == 0.0
    assert ("rally point reached, landing" in h.events) == (landing != (0.0, 0.0))


SQUARE60 = Geofence(polygons=(Polygon(True, ((60.0, 60.0), (60.0, -60.0), (-60.0, -60.0), (-60.0, 60.0))),))


def _hovering(h, altitude=5.0):
    h.fc.set_takeoff_altitude(altitude)
    assert h.fc.arm()[0] and h.fc.set_mode(Mode.TAKEOFF)[0]
    h.run_until(lambda: h.fc.mode is Mode.HOLD, 60.0)


def test_a_reposition_outside_the_fence_is_accepted_reported_and_not_flown():
    """PX4's navigator checks a DO_REPOSITION target first (GF_ACTION hold or stronger): the command is accepted,
    "Reposition is outside geofence" is reported, and the vehicle keeps its Hold."""
    h = FenceHarness(GF_HOLD, fence=SQUARE60)
    _hovering(h)
    start = h.sim.state.position
    assert h.fc.reposition((100.0, 0.0, -5.0), math.nan)[0]
    h.step(30.0)
    assert (SEVERITY_CRITICAL, "Reposition is outside geofence") in h.alerts
    assert h.fc.mode is Mode.HOLD and math.dist(h.sim.state.position, start) < 0.5
    assert not h.said("Geofence violated")
    assert h.fc.reposition((40.0, 0.0, -5.0), math.nan)[0]  # inside: flown
    h.run_until(lambda: math.dist(h.sim.state.position, (40.0, 0.0, -5.0)) < 0.5, 40.0)
    far = FenceHarness(GF_HOLD, fence=Geofence(), max_hor_dist=50.0)  # PX4's home cylinder counts too
    _hovering(far)
    assert far.fc.reposition((0.0, 70.0, -5.0), math.nan)[0]
    far.step(10.0)
    assert far.said("Reposition is outside geofence")
    assert math.hypot(*far.sim.state.position[:2]) < 0.5


def test_a_warning_fence_lets_the_reposition_fly():
    h = FenceHarness(GF_WARN, fence=SQUARE60)
    _hovering(h)
    assert h.fc.reposition((70.0, 0.0, -5.0), math.nan)[0]
    h.step(30.0)
    assert h.north > 65.0 and not h.said("Reposition is outside geofence") and h.said("Geofence violated")


def test_a_breach_while_holding_a_reposition_target_holds_at_the_breach():
    """The target (80 m north) is allowed, the way there crosses an exclusion circle (30..60 m north): at the breach
    the vehicle holds where it is, not at the target it was holding."""
    excl = Geofence(circles=(Circle(False, (45.0, 0.0), 15.0),))
    h = FenceHarness(GF_HOLD, fence=excl, profile="px4")  # PX4's speeds and braking
    _hovering(h)
    assert h.fc.reposition((80.0, 0.0, -5.0), math.nan)[0]
    h.run_until(lambda: h.said("Geofence violated"), 30.0)
    h.step(20.0)
    assert h.fc.mode is Mode.HOLD and h.said("Failsafe activated: geofence violated, holding")
    assert not h.said("Reposition is outside")
    assert 29.5 < h.north < 31.5  # back at the breach (on the estimate), at the circle's edge, far from the target
    assert len([t for _, t in h.alerts if t.startswith("Failsafe activated")]) == 1  # the breach's one Hold
    assert h.sim.state.velocity[0] == pytest.approx(0.0, abs=0.05)


def test_rtl_flies_round_an_exclusion_area_across_its_way_home():
    """PX4's geofence avoidance for a direct return: the vehicle 50 m north of home, an exclusion wall across the
    line home (20..30 m north, ±10 m east): it returns round the wall's corners, never inside it, and lands home."""
    wall = Geofence(polygons=(Polygon(False, ((20.0, -10.0), (20.0, 10.0), (30.0, 10.0), (30.0, -10.0))),))
    h = FenceHarness(GF_WARN, fence=wall, profile="px4")
    _hovering(h)
    assert h.fc.reposition((50.0, 0.0, -5.0), math.nan)[0]  # round the wall: the reposition crosses it
    h.fc.load_geofence(Geofence())
    h.run_until(lambda: math.dist(h.sim.state.position[:2], (50.0, 0.0)) < 0.5, 60.0)
    h.fc.load_geofence(wall)
    assert h.fc.set_mode(Mode.RTL)[0]
    worst = math.inf
    while h.fc.armed and h.fc.time < 300.0:
        h.step(0.1)
        n, e, _ = h.sim.state.position
        if 15.0 < n < 35.0:
            worst = min(worst, abs(e) - 10.0)  # clearance beside the wall
        assert inside(wall, (n, e))
    assert not h.fc.armed and math.hypot(*h.sim.state.position[:2]) < 1.0
    assert worst > 2.0


def test_arming_in_mission_mode_needs_a_mission_that_keeps_to_the_fence():
    """PX4's mission feasibility check: a waypoint outside the fence, or a leg through an exclusion area, refuses
    arming in MISSION mode (the mode itself may be selected); GF_ACTION 0 checks nothing."""
    wall = Geofence(polygons=(Polygon(False, ((20.0, -10.0), (20.0, 10.0), (30.0, 10.0), (30.0, -10.0))),))
    through = ((0.0, 50.0, 5.0, 0.0),)  # ENU: 50 m north, both ends allowed, the leg crosses the wall
    h = FenceHarness(GF_HOLD, fence=wall, waypoints=through)
    assert h.fc.set_mode(Mode.MISSION)[0]
    h.step(0.1)
    ok, why = h.fc.arm()
    assert not ok and "crosses the geofence" in why and h.fc.arming_refusal() == why
    short = FenceHarness(GF_HOLD, fence=wall, waypoints=((0.0, 15.0, 5.0, 0.0),))
    assert short.fc.set_mode(Mode.MISSION)[0]
    short.step(0.1)
    assert short.fc.arm()[0]
    out = FenceHarness(GF_HOLD, fence=SQUARE60, waypoints=((0.0, 80.0, 5.0, 0.0),))
    assert out.fc.set_mode(Mode.MISSION)[0]
    out.step(0.1)
    assert "outside the geofence" in (out.fc.arm()[1] or "")
    off = FenceHarness(GF_NONE, fence=wall, waypoints=through)
    assert off.fc.set_mode(Mode.MISSION)[0]
    off.step(0.1)
    assert off.fc.arm()[0]
    hold = FenceHarness(GF_HOLD, fence=wall, waypoints=through)  # not in MISSION mode: no mission check
    assert hold.fc.arm()[0]


def test_clearance_to_the_nearest_boundary():
    p = GeofenceParams(max_hor_dist=100.0)
    assert clearance(SQUARE60, p, (10.0, 0.0, -5.0)) == pytest.approx(50.0)  # the north edge
    assert clearance(Geofence(), p, (0.0, 70.0, -5.0)) == pytest.approx(30.0)  # the home cylinder
    excl = Geofence(circles=(Circle(False, (0.0, 30.0), 10.0),))
    assert clearance(excl, GeofenceParams(), (0.0, 0.0, 0.0)) == pytest.approx(20.0)
    assert clearance(Geofence(), GeofenceParams(), (0.0, 0.0, 0.0)) == math.inf


def test_the_contingency_margin_holds_short_of_the_fence_and_refuses_what_would_enter_it():
    """GF_CONT_H_MARGIN 20 inside a ±60 m fence: a mission north holds at the margin (40 m), once; a Go-to into the
    margin is accepted and not flown; arming in the margin and a mission ending in it are refused."""
    h = FenceHarness(GF_HOLD, fence=SQUARE60, waypoints=((0.0, 55.0, 5.0, 0.0),), profile="px4", cont_margin=20.0)
    _fly_mission(h, 40.0)
    assert h.fc.mode is Mode.HOLD and h.said("Geofence contingency") and not h.said("Geofence violated")
    assert 38.0 < h.north < 43.0 and h.said("Failsafe activated: geofence margin, holding")
    assert h.fc.reposition((50.0, 0.0, -5.0), math.nan)[0]
    h.step(10.0)
    assert h.said("Reposition is outside geofence") and h.north < 43.0
    assert h.fc.reposition((0.0, 0.0, -5.0), math.nan)[0]  # out of the margin: flown
    h.run_until(lambda: math.hypot(*h.sim.state.position[:2]) < 1.0, 40.0)
    tight = FenceHarness(GF_HOLD, fence=SQUARE60, cont_margin=70.0)  # home is 60 m from every edge
    ok, why = tight.fc.arm()
    assert not ok and why == "arming refused: vehicle in the geofence's contingency margin"
    ends_in = FenceHarness(GF_HOLD, fence=SQUARE60, waypoints=((0.0, 50.0, 5.0, 0.0),), cont_margin=20.0)
    assert ends_in.fc.set_mode(Mode.MISSION)[0]
    ends_in.step(0.1)
    assert "contingency margin" in ends_in.fc.arm()[1]


def test_a_contingency_return_flies_home_out_of_the_margin():
    h = FenceHarness(
        GF_HOLD,
        fence=SQUARE60,
        waypoints=((0.0, 55.0, 5.0, 0.0),),
        profile="px4",
        cont_margin=20.0,
        cont_action=GF_RETURN,
    )
    _fly_mission(h, 30.0)
    h.run_until(lambda: not h.fc.armed, 120.0)
    assert math.hypot(*h.sim.state.position[:2]) < 1.0 and h.said("geofence margin, returning")
    assert len([t for _, t in h.alerts if t.startswith("Failsafe activated")]) == 1


def test_a_geofence_return_first_holds_com_fail_act_t_and_a_mode_switch_cancels_it():
    """PX4's failsafe delay: with COM_FAIL_ACT_T 5 a breach with GF_ACTION 3 holds 5 s, then returns; the pilot
    switching mode in those 5 s keeps control (here: back to MISSION, which then flies on)."""
    h = FenceHarness(GF_RETURN, delay=5.0)
    _fly_mission(h, 0.01)
    h.run_until(lambda: h.said("Geofence: returning in 5 s"), 20.0)
    assert h.fc.mode is Mode.HOLD
    waited = h.run_until(lambda: h.fc.mode is Mode.RTL, 10.0)
    assert 4.8 < waited <= 5.1 and h.said("Failsafe activated: geofence violated, returning")
    k = FenceHarness(GF_LAND, delay=5.0)
    _fly_mission(k, 0.01)
    k.run_until(lambda: k.said("Geofence: landing in 5 s"), 20.0)
    assert k.fc.set_mode(Mode.MISSION)[0]
    k.step(8.0)
    assert k.fc.mode is Mode.MISSION and not k.said("Failsafe activated")

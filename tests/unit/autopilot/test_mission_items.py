"""Mission items to guidance waypoints: frames, altitudes, hold times, land approach, speed changes, refusals."""

import math

import pytest

from autopilot import mission as mw
from autopilot.common import mission as mi
from autopilot.common.geo import DEFAULT_HOME, ned_to_geodetic
from autopilot.common.mission import MissionItem
from autopilot.common.simlink.mavframe import mavlink as m
from autopilot.control.guidance import ACTION, INTERNAL_SEQ, LAND, RTL, WAYPOINT

NAN = math.nan


def _global(seq, n, e, z, frame=m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd=m.MAV_CMD_NAV_WAYPOINT, p=(0, 0, 0, NAN)):
    g = ned_to_geodetic(DEFAULT_HOME, n, e, 0.0)
    return MissionItem(seq, frame, cmd, 0, 1, *p, round(g.lat * 1e7), round(g.lon * 1e7), z)


def test_frames_and_altitudes():
    items = [
        _global(0, 3.0, 4.0, 2.0),
        _global(1, 3.0, 4.0, DEFAULT_HOME.alt + 5.0, frame=m.MAV_FRAME_GLOBAL_INT),
        MissionItem(2, m.MAV_FRAME_LOCAL_NED, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 2.0, 1.5, 0, 90.0, 10_000, -20_000, -3.0),
    ]
    wps = mw.to_waypoints(items, DEFAULT_HOME, (0.0, 0.0, 0.0))
    assert wps[0].position == pytest.approx((3.0, 4.0, -2.0), abs=0.02) and math.isnan(wps[0].yaw)
    assert wps[1].position[2] == pytest.approx(-5.0)  # AMSL 5 m above home
    w = wps[2]
    assert w.position == pytest.approx((1.0, -2.0, -3.0)) and w.hold_time == 2.0 and w.acceptance_radius == 1.5
    assert w.yaw == pytest.approx(math.pi / 2)


def test_land_approach_rtl_and_speed():
    speed = MissionItem(1, m.MAV_FRAME_MISSION, m.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1, 3.0, -1, 0, 0, 0, NAN)
    rtl = MissionItem(3, m.MAV_FRAME_MISSION, m.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 1, NAN, NAN, NAN, NAN, 0, 0, 0.0)
    items = [_global(0, 0, 0, 2.0), speed, _global(2, 5, 0, 0.0, cmd=m.MAV_CMD_NAV_LAND), rtl]
    wps = mw.to_waypoints(items, DEFAULT_HOME, (0.0, 0.0, 0.0))
    kinds = [(w.kind, w.seq) for w in wps]
    assert kinds == [(WAYPOINT, 0), (ACTION, 1), (WAYPOINT, INTERNAL_SEQ), (LAND, 2), (RTL, 3)]
    assert wps[1].speed == 3.0
    assert wps[2].position[2] == pytest.approx(-2.0)  # over the landing point at the previous altitude


@pytest.mark.parametrize(
    "item, result",
    [
        (
            MissionItem(0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_DO_SET_SERVO, 0, 1, 0, 0, 0, 0, 0, 0, 0),
            m.MAV_MISSION_UNSUPPORTED,
        ),
        (
            MissionItem(0, m.MAV_FRAME_BODY_FRD, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, 0, 0, 1),
            m.MAV_MISSION_UNSUPPORTED_FRAME,
        ),
        (
            MissionItem(0, 3, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, 0, 1_900_000_000, 1),
            m.MAV_MISSION_INVALID_PARAM6_Y,
        ),
        (MissionItem(0, 3, m.MAV_CMD_NAV_WAYPOINT, 0, 1, -1, 0, 0, 0, 0, 0, 1), m.MAV_MISSION_INVALID_PARAM1),
        (MissionItem(0, 3, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, 0, 0, NAN), m.MAV_MISSION_INVALID_PARAM7),
        (MissionItem(0, 2, m.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1, NAN, -1, 0, 0, 0, 0), m.MAV_MISSION_INVALID_PARAM2),
    ],
)
def test_refused_items(item, result):
    assert mi.validate(item) == result

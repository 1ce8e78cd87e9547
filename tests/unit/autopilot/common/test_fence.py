"""Fence and rally items and the fence geometry (PX4 mavlink_mission.cpp's checks, geofence.cpp's rule)."""

import math

import pytest

from autopilot.common import fence as fe
from autopilot.common.geo import DEFAULT_HOME, ned_to_geodetic
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.mission import MissionItem

REL = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
INC = m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
EXC = m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CIRCLE_INC = m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
CIRCLE_EXC = m.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION


def item(seq, command, north, east, p1=0.0, z=0.0, frame=REL):
    g = ned_to_geodetic(DEFAULT_HOME, north, east, 0.0)
    return MissionItem(seq, frame, command, 0, 1, p1, 0.0, 0.0, 0.0, round(g.lat * 1e7), round(g.lon * 1e7), z, 1)


def square(seq0, command, half, center=(0.0, 0.0)):
    c = ((half, half), (half, -half), (-half, -half), (-half, half))
    return [item(seq0 + i, command, center[0] + n, center[1] + e, 4) for i, (n, e) in enumerate(c)]


def test_point_in_polygon_and_circle():
    sq = ((10.0, 10.0), (10.0, -10.0), (-10.0, -10.0), (-10.0, 10.0))
    assert fe.in_polygon((0.0, 0.0), sq) and fe.in_polygon((9.9, -9.9), sq)
    assert not fe.in_polygon((10.1, 0.0), sq) and not fe.in_polygon((0.0, -30.0), sq)
    concave = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (5.0, 2.0), (0.0, 10.0))  # a notch from the east side
    assert fe.in_polygon((2.0, 1.0), concave) and not fe.in_polygon((5.0, 6.0), concave)
    c = fe.Circle(True, (5.0, 5.0), 3.0)
    assert fe.in_circle((5.0, 7.9), c) and not fe.in_circle((5.0, 8.1), c)


def test_inside_means_in_one_inclusion_and_in_no_exclusion():
    inc = fe.Polygon(True, ((10.0, 10.0), (10.0, -10.0), (-10.0, -10.0), (-10.0, 10.0)))
    exc = fe.Circle(False, (5.0, 5.0), 2.0)
    other = fe.Circle(True, (30.0, 0.0), 5.0)
    g = fe.Geofence((inc,), (exc, other))
    assert fe.inside(g, (0.0, 0.0)) and fe.inside(g, (30.0, 2.0))  # in either inclusion
    assert not fe.inside(g, (5.0, 5.5))  # in the exclusion, although inside the polygon
    assert not fe.inside(g, (20.0, 0.0))  # in no inclusion
    only_exclusion = fe.Geofence((), (exc,))
    assert fe.inside(only_exclusion, (100.0, 100.0)) and not fe.inside(only_exclusion, (5.0, 5.0))
    assert fe.inside(fe.Geofence(), (1e6, 1e6)) and fe.Geofence().empty


def test_build_fence_puts_the_areas_on_the_local_plane():
    items = [*square(0, INC, 20.0), *square(4, EXC, 3.0, center=(10.0, 0.0))]
    items.append(item(8, CIRCLE_EXC, -10.0, 5.0, p1=2.5))
    items.append(item(9, m.MAV_CMD_NAV_FENCE_RETURN_POINT, 1.0, 2.0, z=5.0))
    g = fe.build_fence(items, DEFAULT_HOME)
    assert [p.inclusion for p in g.polygons] == [True, False] and len(g.polygons[0].vertices) == 4
    assert g.polygons[0].vertices[0] == pytest.approx((20.0, 20.0), abs=0.02)
    (c,) = g.circles
    assert not c.inclusion and c.radius == 2.5 and c.center == pytest.approx((-10.0, 5.0), abs=0.02)
    assert g.return_point == pytest.approx((1.0, 2.0, -5.0), abs=0.02)
    assert fe.inside(g, (0.0, 0.0)) and not fe.inside(g, (10.0, 0.0)) and not fe.inside(g, (-10.0, 5.5))


@pytest.mark.parametrize(
    ("it", "result"),
    [
        (item(0, INC, 1, 1, p1=4), m.MAV_MISSION_ACCEPTED),
        (item(0, INC, 1, 1, p1=2), m.MAV_MISSION_INVALID_PARAM1),  # too few vertices
        (item(0, EXC, 1, 1, p1=math.nan), m.MAV_MISSION_INVALID_PARAM1),
        (item(0, EXC, 1, 1, p1=math.inf), m.MAV_MISSION_INVALID_PARAM1),
        (item(0, EXC, 1, 1, p1=-1), m.MAV_MISSION_INVALID_PARAM1),
        (item(0, EXC, 1, 1, p1=64.5), m.MAV_MISSION_INVALID_PARAM1),  # 65: more than the fence holds
        (item(0, EXC, 1, 1, p1=65536), m.MAV_MISSION_INVALID_PARAM1),
        (item(0, EXC, 1, 1, p1=2.5), m.MAV_MISSION_ACCEPTED),  # 3: halves round up
        (item(0, EXC, 1, 1, p1=64.4), m.MAV_MISSION_ACCEPTED),
        (item(0, CIRCLE_INC, 1, 1, p1=10), m.MAV_MISSION_ACCEPTED),
        (item(0, CIRCLE_INC, 1, 1, p1=0), m.MAV_MISSION_INVALID_PARAM1),
        (item(0, m.MAV_CMD_NAV_FENCE_RETURN_POINT, 1, 1), m.MAV_MISSION_ACCEPTED),
        (item(0, m.MAV_CMD_NAV_WAYPOINT, 1, 1), m.MAV_MISSION_UNSUPPORTED),
        (item(0, m.MAV_CMD_NAV_RALLY_POINT, 1, 1), m.MAV_MISSION_UNSUPPORTED),
        (item(0, INC, 1, 1, p1=4, frame=m.MAV_FRAME_LOCAL_NED), m.MAV_MISSION_UNSUPPORTED_FRAME),
        (item(0, INC, 1, 1, p1=4, frame=m.MAV_FRAME_MISSION), m.MAV_MISSION_UNSUPPORTED),
        (item(0, INC, 1, 1, p1=4)._replace(x=int(95e7)), m.MAV_MISSION_INVALID_PARAM5_X),
    ],
)
def test_fence_item_validation(it, result):
    assert fe.validate_fence_item(it) == result


def test_rally_item_validation():
    assert fe.validate_rally_item(item(0, m.MAV_CMD_NAV_RALLY_POINT, 5, 5, z=10)) == m.MAV_MISSION_ACCEPTED
    assert fe.validate_rally_item(item(0, m.MAV_CMD_NAV_WAYPOINT, 5, 5)) == m.MAV_MISSION_UNSUPPORTED
    assert fe.validate_rally_item(item(0, m.MAV_CMD_NAV_RALLY_POINT, 5, 5, z=math.nan)) == m.MAV_MISSION_INVALID_PARAM7
    bad = item(0, m.MAV_CMD_NAV_RALLY_POINT, 5, 5, frame=m.MAV_FRAME_LOCAL_NED)
    assert fe.validate_rally_item(bad) == m.MAV_MISSION_UNSUPPORTED_FRAME
    (p,) = fe.rally_points([item(0, m.MAV_CMD_NAV_RALLY_POINT, 30, -20, z=10)], DEFAULT_HOME)
    assert p == pytest.approx((30.0, -20.0, -10.0), abs=0.02)


def test_a_polygon_must_be_its_count_of_consecutive_vertices():
    ok = [*square(0, INC, 10.0), item(4, CIRCLE_INC, 0, 0, p1=50), *square(5, EXC, 2.0)]
    assert fe.validate_fence(ok) == (m.MAV_MISSION_ACCEPTED, "")
    short = square(0, INC, 10.0)[:3]
    assert fe.validate_fence(short)[0] == m.MAV_MISSION_INVALID
    mixed = [*square(0, INC, 10.0)[:2], *square(2, EXC, 10.0)[:2]]
    assert fe.validate_fence(mixed)[0] == m.MAV_MISSION_INVALID
    interrupted = [*square(0, INC, 10.0)[:2], item(2, CIRCLE_INC, 0, 0, p1=5), *square(3, INC, 10.0)[:2]]
    result, why = fe.validate_fence(interrupted)
    assert result == m.MAV_MISSION_INVALID and "item 0" in why


def test_a_vertex_count_is_stored_rounded():
    sent = [it._replace(param1=3.4) for it in square(0, INC, 10.0)[:3]]
    assert fe.validate_fence(sent)[0] == m.MAV_MISSION_ACCEPTED
    assert [it.param1 for it in fe.stored_fence_items(sent)] == [3.0, 3.0, 3.0]
    circle = item(0, CIRCLE_INC, 0, 0, p1=12.5)
    assert fe.stored_fence_items([circle]) == [circle]

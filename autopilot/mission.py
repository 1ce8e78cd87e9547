"""Mission items (autopilot/common/mission.py) converted into guidance waypoints in the local NED frame."""

from __future__ import annotations

import math

from autopilot.common.geo import GeoPoint, geodetic_to_ned
from autopilot.common.mission import RELATIVE_FRAMES, MissionItem, float_xy
from autopilot.control.guidance import ACTION, INTERNAL_SEQ, LAND, RTL, WAYPOINT, Waypoint

from pymavlink.dialects.v20 import common as m  # isort: skip

DEFAULT_ACCEPTANCE_RADIUS = 0.5  # m (IMAV-M's)


def _ned(item: MissionItem, home: GeoPoint, prev: tuple[float, float, float]) -> tuple[float, float, float]:
    if item.frame == m.MAV_FRAME_LOCAL_NED:
        n, e = float_xy(item)
        return (n, e, item.z)
    lat, lon = float_xy(item)
    if item.x == 0 and item.y == 0:  # "here": PX4 keeps the current position for 0/0
        n, e = prev[0], prev[1]
    else:
        n, e, _ = geodetic_to_ned(home, GeoPoint(lat, lon, home.alt))
    down = -item.z if item.frame in RELATIVE_FRAMES else home.alt - item.z
    return (n, e, down)


def to_waypoints(items: list[MissionItem], home: GeoPoint, start: tuple[float, float, float]) -> tuple[Waypoint, ...]:
    """Guidance waypoints for a validated mission; ``start`` is where a 0/0 position means "here"."""
    out: list[Waypoint] = []
    prev = start
    for it in items:
        yaw = math.radians(it.param4) if math.isfinite(it.param4) else math.nan
        if it.command == m.MAV_CMD_NAV_WAYPOINT:
            pos = _ned(it, home, prev)
            radius = it.param2 if math.isfinite(it.param2) and it.param2 > 0 else DEFAULT_ACCEPTANCE_RADIUS
            hold = it.param1 if math.isfinite(it.param1) else 0.0
            out.append(Waypoint(pos, yaw, radius, 5.0, hold, WAYPOINT, it.seq))
            prev = pos
        elif it.command == m.MAV_CMD_NAV_TAKEOFF:
            pos = _ned(it, home, prev)
            pos = (prev[0], prev[1], pos[2])  # PX4 climbs over the current position
            out.append(Waypoint(pos, math.nan, DEFAULT_ACCEPTANCE_RADIUS, 5.0, 0.0, WAYPOINT, it.seq))
            prev = pos
        elif it.command == m.MAV_CMD_NAV_LOITER_TIME:
            pos = _ned(it, home, prev)
            hold = it.param1 if math.isfinite(it.param1) else 0.0
            out.append(Waypoint(pos, math.nan, DEFAULT_ACCEPTANCE_RADIUS, 5.0, hold, WAYPOINT, it.seq))
            prev = pos
        elif it.command == m.MAV_CMD_NAV_LAND:
            pos = _ned(it, home, prev) if math.isfinite(it.z) else prev
            over = (pos[0], pos[1], prev[2])  # fly over the landing point first (PX4 does), then descend
            out.append(Waypoint(over, math.nan, DEFAULT_ACCEPTANCE_RADIUS, 5.0, 0.0, WAYPOINT, INTERNAL_SEQ))
            out.append(Waypoint(over, yaw, DEFAULT_ACCEPTANCE_RADIUS, 5.0, 0.0, LAND, it.seq))
        elif it.command == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            out.append(Waypoint(prev, math.nan, DEFAULT_ACCEPTANCE_RADIUS, 5.0, 0.0, RTL, it.seq))
        else:  # DO_CHANGE_SPEED: a new speed limit from here on (-1/-2: unchanged)
            speed = it.param2 if math.isfinite(it.param2) and it.param2 > 0 else math.nan
            out.append(Waypoint(prev, math.nan, DEFAULT_ACCEPTANCE_RADIUS, 5.0, 0.0, ACTION, it.seq, speed))
    return tuple(out)

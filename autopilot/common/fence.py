"""Geofence and rally items as they travel over MAVLink, their validation, and the fence geometry (pure).

Items are validated as PX4's src/modules/mavlink/mavlink_mission.cpp does (``parse_mavlink_mission_item`` and the
fence check of ``handle_mission_item_both``): fence and rally items carry a global position (frames GLOBAL,
GLOBAL_INT, GLOBAL_RELATIVE_ALT(_INT)); a polygon vertex carries the polygon's vertex count in param1, rounded to
the nearest integer and stored rounded (not finite, fewer than 3 or more than the fence holds: INVALID_PARAM1; a
polygon whose vertices are not that many consecutive items of one command and count: INVALID), a circle its
radius. The geometry follows PX4 src/modules/navigator/geofence.cpp
(``isInsidePolygonOrCircle``): a position is inside the fence when it is inside at least one inclusion area (if
there is any) and outside every exclusion area. Areas are tested on the local NED plane about home
(autopilot/common/geo.py), horizontally only; the altitude limit is GF_MAX_VER_DIST's (docs/px4-compatibility.md
§10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.common.compiled import python_class
from autopilot.common.geo import GeoPoint, geodetic_to_ned
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.mission import GLOBAL_FRAMES, RELATIVE_FRAMES, MissionItem, float_xy

POLYGON_COMMANDS = (m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
CIRCLE_COMMANDS = (m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, m.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION)
FENCE_COMMANDS = (*POLYGON_COMMANDS, *CIRCLE_COMMANDS, m.MAV_CMD_NAV_FENCE_RETURN_POINT)
RALLY_COMMANDS = (m.MAV_CMD_NAV_RALLY_POINT,)
INCLUSION = (m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION)
# PX4's MAX_COUNT for the fence and rally types: its dataman sizes (dataman.h DM_KEY_FENCE_POINTS_MAX,
# DM_KEY_SAFE_POINTS_MAX); a larger COUNT is refused with NO_SPACE.
MAX_FENCE_ITEMS = 64
MAX_RALLY_ITEMS = 32

Point2 = tuple[float, float]  # north, east (m)


@python_class
@dataclass(frozen=True)
class Polygon:
    inclusion: bool
    vertices: tuple[Point2, ...]


@python_class
@dataclass(frozen=True)
class Circle:
    inclusion: bool
    center: Point2
    radius: float  # m


@python_class
@dataclass(frozen=True)
class Geofence:
    """The stored fence on the local NED plane; empty when nothing was uploaded."""

    polygons: tuple[Polygon, ...] = ()
    circles: tuple[Circle, ...] = ()
    return_point: tuple[float, float, float] | None = None  # NED; stored and echoed, not flown to (§10)

    @property
    def empty(self) -> bool:
        return not self.polygons and not self.circles


def _position(item: MissionItem) -> int:
    """ACCEPTED, or why a fence/rally item's position is refused."""
    if item.frame not in GLOBAL_FRAMES:
        # PX4: MAV_FRAME_MISSION knows no fence or rally command (UNSUPPORTED), any other frame is UNSUPPORTED_FRAME
        return m.MAV_MISSION_UNSUPPORTED if item.frame == m.MAV_FRAME_MISSION else m.MAV_MISSION_UNSUPPORTED_FRAME
    lat, lon = float_xy(item)
    if not -90.0 <= lat <= 90.0:
        return m.MAV_MISSION_INVALID_PARAM5_X
    if not -180.0 <= lon <= 180.0:
        return m.MAV_MISSION_INVALID_PARAM6_Y
    return m.MAV_MISSION_ACCEPTED


def validate_fence_item(item: MissionItem) -> int:
    """MAV_MISSION_RESULT for one item of a fence upload."""
    if item.command not in FENCE_COMMANDS:
        return m.MAV_MISSION_UNSUPPORTED
    result = _position(item)
    if result != m.MAV_MISSION_ACCEPTED:
        return result
    if item.command in POLYGON_COMMANDS and vertex_count(item) is None:
        return m.MAV_MISSION_INVALID_PARAM1
    if item.command in CIRCLE_COMMANDS and not (math.isfinite(item.param1) and item.param1 > 0):
        return m.MAV_MISSION_INVALID_PARAM1
    return m.MAV_MISSION_ACCEPTED


def vertex_count(item: MissionItem) -> int | None:
    """A polygon vertex's count, param1 rounded to the nearest integer (halves up); None when it is not a count
    of 3 up to MAX_FENCE_ITEMS."""
    if not math.isfinite(item.param1):
        return None
    n = math.floor(item.param1 + 0.5)
    return n if 3 <= n <= MAX_FENCE_ITEMS else None


def stored_fence_items(items: list[MissionItem]) -> list[MissionItem]:
    """What a validated fence upload stores: each vertex with its rounded count, as the download returns it."""
    return [it._replace(param1=float(vertex_count(it) or 0)) if it.command in POLYGON_COMMANDS else it for it in items]


def validate_rally_item(item: MissionItem) -> int:
    """MAV_MISSION_RESULT for one item of a rally upload."""
    if item.command not in RALLY_COMMANDS:
        return m.MAV_MISSION_UNSUPPORTED
    result = _position(item)
    if result == m.MAV_MISSION_ACCEPTED and not math.isfinite(item.z):
        return m.MAV_MISSION_INVALID_PARAM7
    return result


def validate_fence(items: list[MissionItem]) -> tuple[int, str]:
    """A whole fence: each polygon is param1 consecutive vertices of one command with the same count."""
    i = 0
    while i < len(items):
        it = items[i]
        if it.command not in POLYGON_COMMANDS:
            i += 1
            continue
        n = vertex_count(it) or 0
        run = items[i : i + n]
        if len(run) < n or any(v.command != it.command or vertex_count(v) != n for v in run):
            return m.MAV_MISSION_INVALID, f"polygon at item {it.seq} incomplete"
        i += n
    return m.MAV_MISSION_ACCEPTED, ""


def _ned(item: MissionItem, home: GeoPoint) -> tuple[float, float, float]:
    lat, lon = float_xy(item)
    alt = item.z if math.isfinite(item.z) else 0.0
    amsl = home.alt + alt if item.frame in RELATIVE_FRAMES else alt
    return geodetic_to_ned(home, GeoPoint(lat, lon, amsl))


def build_fence(items: list[MissionItem], home: GeoPoint) -> Geofence:
    """The fence of a validated upload (validate_fence_item on each, validate_fence on all)."""
    polygons: list[Polygon] = []
    circles: list[Circle] = []
    ret = None
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in POLYGON_COMMANDS:
            n = vertex_count(it) or 0
            verts = tuple(_ned(v, home)[:2] for v in items[i : i + n])
            polygons.append(Polygon(it.command in INCLUSION, verts))
            i += n
            continue
        if it.command in CIRCLE_COMMANDS:
            north, east, _ = _ned(it, home)
            circles.append(Circle(it.command in INCLUSION, (north, east), float(it.param1)))
        elif it.command == m.MAV_CMD_NAV_FENCE_RETURN_POINT:
            ret = _ned(it, home)
        i += 1
    return Geofence(tuple(polygons), tuple(circles), ret)


def rally_points(items: list[MissionItem], home: GeoPoint) -> tuple[tuple[float, float, float], ...]:
    """The NED positions of validated rally items."""
    return tuple(_ned(it, home) for it in items)


def in_polygon(p: Point2, vertices: tuple[Point2, ...]) -> bool:
    """Even-odd ray casting along +east (PX4's insidePolygon); a point on an edge may fall either side."""
    inside = False
    n = len(vertices)
    for k in range(n):
        (n1, e1), (n2, e2) = vertices[k], vertices[k - 1]
        if (n1 > p[0]) != (n2 > p[0]) and p[1] < (e2 - e1) * (p[0] - n1) / (n2 - n1) + e1:
            inside = not inside
    return inside


def in_circle(p: Point2, c: Circle) -> bool:
    return math.hypot(p[0] - c.center[0], p[1] - c.center[1]) < c.radius


def inside(fence: Geofence, p: Point2) -> bool:
    """PX4's rule: inside an inclusion area (when there is one) and outside every exclusion area."""
    any_inclusion = False
    in_inclusion = False
    for poly in fence.polygons:
        hit = in_polygon(p, poly.vertices)
        if poly.inclusion:
            any_inclusion = True
            in_inclusion = in_inclusion or hit
        elif hit:
            return False
    for c in fence.circles:
        hit = in_circle(p, c)
        if c.inclusion:
            any_inclusion = True
            in_inclusion = in_inclusion or hit
        elif hit:
            return False
    return in_inclusion or not any_inclusion

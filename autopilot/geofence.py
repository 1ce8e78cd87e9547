"""The geofence test, PX4's way (navigator/geofence.cpp): the fence uploaded over MAVLink (autopilot/common/fence.py)
and PX4's home cylinder (GF_MAX_HOR_DIST, GF_MAX_VER_DIST; 0 disables each), and PX4's contingency margin
(GF_CONT_H_MARGIN: GF_CONT_ACTION within that horizontal distance of the cylinder or of a fence area).

What a breach makes the vehicle do (GF_ACTION, once per breach) is decided with the other failsafes in
autopilot/failsafe.py (FenceCheck). docs/px4-compatibility.md §10 has the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.common.compiled import python_class
from autopilot.common.fence import Geofence, Point2, in_circle, in_polygon, inside
from autopilot.common.linalg3 import Vec3
from autopilot.paramspec import px4

# GF_ACTION (PX4 numbering)
GF_NONE, GF_WARN, GF_HOLD, GF_RETURN, GF_TERMINATE, GF_LAND = range(6)


@python_class
@dataclass(frozen=True)
class GeofenceParams:
    """PX4 SITL's defaults (navigator/geofence_params.c)."""

    action: int = px4(
        GF_HOLD, "GF_ACTION", 0, 5, "", "geofence breach: 0 none, 1 warn, 2 hold, 3 RTL, 4 terminate, 5 land"
    )
    max_hor_dist: float = px4(0.0, "GF_MAX_HOR_DIST", 0.0, 10000.0, "m", "max horizontal distance from home (0: off)")
    max_ver_dist: float = px4(0.0, "GF_MAX_VER_DIST", 0.0, 10000.0, "m", "max height above home (0: off)")
    cont_margin: float = px4(
        0.0,
        "GF_CONT_H_MARGIN",
        0.0,
        10000.0,
        "m",
        "contingency geofence: GF_CONT_ACTION within this distance of GF_MAX_HOR_DIST or of a fence area (0: off)",
    )
    cont_action: int = px4(
        GF_HOLD, "GF_CONT_ACTION", 1, 5, "", "contingency geofence action: 1 warn, 2 hold, 3 RTL, 4 terminate, 5 land"
    )


def breach(fence: Geofence, p: GeofenceParams, position: Vec3) -> str | None:
    """Why the NED ``position`` (home at the origin) is outside, or None when it is inside everything. The
    distance texts are PX4's (geofence.cpp) with whole metres, so they fit one 50-character STATUSTEXT."""
    north, east, down = position
    if p.max_ver_dist > 0 and -down > p.max_ver_dist:
        return f"Geofence exceeded max vertical distance by {-down - p.max_ver_dist:.0f} m"
    dist = math.hypot(north, east)
    if p.max_hor_dist > 0 and dist > p.max_hor_dist:
        return f"Geofence exceeded max horizontal distance by {dist - p.max_hor_dist:.0f} m"
    if not fence.empty and not inside(fence, (north, east)):
        return "Geofence violated"
    return None


def _edge_distance(p: Point2, vertices: tuple[Point2, ...]) -> float:
    best = math.inf
    for k in range(len(vertices)):
        (n1, e1), (n2, e2) = vertices[k - 1], vertices[k]
        dn, de = n2 - n1, e2 - e1
        L2 = dn * dn + de * de
        t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((p[0] - n1) * dn + (p[1] - e1) * de) / L2))
        best = min(best, math.hypot(n1 + t * dn - p[0], e1 + t * de - p[1]))
    return best


def clearance(fence: Geofence, p: GeofenceParams, position: Vec3) -> float:
    """Horizontal distance from an inside ``position`` to the nearest boundary: the home cylinder, the inclusion
    areas it is in (the deepest counts) and every exclusion area; inf without any."""
    pt = (position[0], position[1])
    out = p.max_hor_dist - math.hypot(*pt) if p.max_hor_dist > 0 else math.inf
    depth = [_edge_distance(pt, a.vertices) for a in fence.polygons if a.inclusion and in_polygon(pt, a.vertices)]
    depth += [c.radius - math.dist(pt, c.center) for c in fence.circles if c.inclusion and in_circle(pt, c)]
    if depth:
        out = min(out, max(depth))
    for a in fence.polygons:
        if not a.inclusion:
            out = min(out, _edge_distance(pt, a.vertices))
    for c in fence.circles:
        if not c.inclusion:
            out = min(out, math.dist(pt, c.center) - c.radius)
    return out


def in_margin(fence: Geofence, p: GeofenceParams, position: Vec3) -> str | None:
    """Why an inside ``position`` is within the contingency margin (GF_CONT_H_MARGIN), or None."""
    if p.cont_margin <= 0 or breach(fence, p, position) is not None:
        return None
    c = clearance(fence, p, position)
    return f"Geofence contingency: {c:.0f} m from the fence" if c < p.cont_margin else None

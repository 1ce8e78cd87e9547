"""The geofence test, PX4's way (navigator/geofence.cpp): the fence uploaded over MAVLink (autopilot/common/fence.py)
and PX4's home cylinder (GF_MAX_HOR_DIST, GF_MAX_VER_DIST; 0 disables each).

What a breach makes the vehicle do (GF_ACTION, once per breach) is decided with the other failsafes in
autopilot/failsafe.py (FenceCheck). docs/px4-compatibility.md §10 has the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.common.fence import Geofence, inside
from autopilot.common.linalg3 import Vec3
from autopilot.paramspec import px4

# GF_ACTION (PX4 numbering)
GF_NONE, GF_WARN, GF_HOLD, GF_RETURN, GF_TERMINATE, GF_LAND = range(6)


@dataclass(frozen=True)
class GeofenceParams:
    """PX4 SITL's defaults (navigator/geofence_params.c)."""

    action: int = px4(
        GF_HOLD, "GF_ACTION", 0, 5, "", "geofence breach: 0 none, 1 warn, 2 hold, 3 RTL, 4 terminate, 5 land"
    )
    max_hor_dist: float = px4(0.0, "GF_MAX_HOR_DIST", 0.0, 10000.0, "m", "max horizontal distance from home (0: off)")
    max_ver_dist: float = px4(0.0, "GF_MAX_VER_DIST", 0.0, 10000.0, "m", "max height above home (0: off)")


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

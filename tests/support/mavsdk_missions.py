"""MAVSDK mission plans the lossy-link test and benchmark both fly: a grid of fly-through waypoints near home, and
the check that a download is the upload."""

from __future__ import annotations

import math

from mavsdk.plugins.mission import MissionItem, MissionPlan

HOME = (47.397742, 8.545594)


def grid_plan(n: int, altitude_offset: float = 0.0) -> MissionPlan:
    """``n`` fly-through waypoints on a 3 m grid near home (the Mission plugin maps each to one NAV_WAYPOINT);
    ``altitude_offset`` makes one run's plan differ from another's."""
    items = []
    for k in range(n):
        north, east = 3.0 * (k // 5), 3.0 * (k % 5)
        lat = HOME[0] + north / 111194.9
        lon = HOME[1] + east / (111194.9 * math.cos(math.radians(HOME[0])))
        alt = 2.0 + 0.1 * k + altitude_offset
        items.append(
            MissionItem(
                latitude_deg=lat,
                longitude_deg=lon,
                relative_altitude_m=alt,
                is_fly_through=True,
                acceptance_radius_m=0.5,
            )
        )
    return MissionPlan(items)


def same_mission(a: MissionPlan, b: MissionPlan) -> bool:
    return len(a.mission_items) == len(b.mission_items) and all(
        abs(x.latitude_deg - y.latitude_deg) < 1e-7
        and abs(x.longitude_deg - y.longitude_deg) < 1e-7
        and abs(x.relative_altitude_m - y.relative_altitude_m) < 1e-3
        for x, y in zip(a.mission_items, b.mission_items)
    )

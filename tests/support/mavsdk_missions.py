"""MAVSDK mission plans the MAVSDK tests, the lossy-link test and benchmark fly: one fly-through waypoint, a grid
of them near home, and the check that a download is the upload."""

from __future__ import annotations

from mavsdk.plugins.mission import MissionItem, MissionPlan

from tests.support.geo import near_home


def waypoint(north: float, east: float, alt: float, **kw) -> MissionItem:
    """A fly-through waypoint ``north``, ``east`` metres from home, ``alt`` above it, 3 m/s, 0.5 m acceptance."""
    lat, lon = near_home(north, east)
    return MissionItem(
        latitude_deg=lat,
        longitude_deg=lon,
        relative_altitude_m=alt,
        speed_m_s=3.0,
        is_fly_through=True,
        acceptance_radius_m=0.5,
        **kw,
    )


def grid_plan(n: int, altitude_offset: float = 0.0) -> MissionPlan:
    """``n`` fly-through waypoints on a 3 m grid near home (the Mission plugin maps each to one NAV_WAYPOINT);
    ``altitude_offset`` makes one run's plan differ from another's."""
    items = []
    for k in range(n):
        north, east = 3.0 * (k // 5), 3.0 * (k % 5)
        lat, lon = near_home(north, east)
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

"""Waypoint guidance (docs/vehicle-model.md §3), in NED with yaw.

A waypoint is accepted when the vehicle is within ``acceptance_radius`` of it and its heading is within
``heading_tolerance_deg`` (compared on the circle, unlike IMAV-M); the next waypoint becomes active at once and the
last one is held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from autopilot.common.linalg3 import Vec3, norm, sub
from autopilot.common.rotations import wrap_pi

WAYPOINT, LAND, RTL, ACTION = "waypoint", "land", "rtl", "action"
INTERNAL_SEQ = -2  # seq of a waypoint a mission conversion adds: not a mission item, never reported


@dataclass(frozen=True)
class Waypoint:
    position: Vec3  # NED, m
    yaw: float  # rad, NED yaw (clockwise from north); NaN: any heading, keep the current one
    acceptance_radius: float = 0.5  # m
    heading_tolerance_deg: float = 5.0
    hold_time: float = 0.0  # s to stay once reached, before the next item
    kind: str = WAYPOINT  # WAYPOINT; LAND or RTL end the mission with that mode; ACTION is passed at once
    seq: int = -1  # mission item this comes from (MISSION_ITEM_REACHED), -1 for local missions
    speed: float = math.nan  # ACTION items: a new horizontal speed limit, m/s (DO_CHANGE_SPEED)


def enu_to_ned_waypoint(x: float, y: float, z: float, heading: float, **kw: Any) -> Waypoint:
    """A paper-style (x, y, z, heading) ENU row as an NED waypoint (docs/conventions.md, Frames and attitude:
    north = y, east = x, down = −z, yaw = π/2 − heading)."""
    return Waypoint((y, x, -z), wrap_pi(math.pi / 2.0 - heading), **kw)


def reached(wp: Waypoint, position: Vec3, yaw: float) -> bool:
    if wp.kind == ACTION:
        return True
    if norm(sub(wp.position, position)) >= wp.acceptance_radius:
        return False
    return math.isnan(wp.yaw) or abs(wrap_pi(wp.yaw - yaw)) < math.radians(wp.heading_tolerance_deg)


@dataclass
class WaypointGuidance:
    """Keeps the active waypoint; ``update`` returns the index of a waypoint accepted in this step, if any."""

    waypoints: tuple[Waypoint, ...]
    active: int = 0
    reached_at: float | None = None  # when the active waypoint was reached (its hold time runs from there)

    def update(self, position: Vec3, yaw: float, t: float = 0.0) -> int | None:
        if self.active >= len(self.waypoints):
            return None
        wp = self.waypoints[self.active]
        if self.reached_at is None and reached(wp, position, yaw):
            self.reached_at = t
        if self.reached_at is not None and t - self.reached_at >= wp.hold_time:
            done = self.active
            self.active += 1
            self.reached_at = None
            return done
        return None

    def restart(self, waypoints: tuple[Waypoint, ...], active: int = 0) -> None:
        """A new mission (or a new current item) replaces the old one."""
        self.waypoints = waypoints
        self.active = active
        self.reached_at = None

    @property
    def target(self) -> Waypoint | None:
        """The waypoint to fly to: the active one, or the last one once all are accepted."""
        if not self.waypoints:
            return None
        return self.waypoints[min(self.active, len(self.waypoints) - 1)]

    @property
    def finished(self) -> bool:
        return self.active >= len(self.waypoints)

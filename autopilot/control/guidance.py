"""Waypoint guidance (vehicle-reference §3), in NED with yaw.

A waypoint is accepted when the vehicle is within ``acceptance_radius`` of it and its heading is within
``heading_tolerance_deg`` (compared on the circle, unlike IMAV-M); the next waypoint becomes active at once and the
last one is held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.linalg3 import Vec3, norm, sub
from autopilot.control.rotations import wrap_pi


@dataclass(frozen=True)
class Waypoint:
    position: Vec3  # NED, m
    yaw: float  # rad, NED yaw (clockwise from north)
    acceptance_radius: float = 0.5  # m
    heading_tolerance_deg: float = 5.0


def enu_to_ned_waypoint(x: float, y: float, z: float, heading: float, **kw: float) -> Waypoint:
    """A paper-style (x, y, z, heading) ENU row as an NED waypoint (conventions: north = y, east = x, down = −z,
    yaw = π/2 − heading)."""
    return Waypoint((y, x, -z), wrap_pi(math.pi / 2.0 - heading), **kw)


def reached(wp: Waypoint, position: Vec3, yaw: float) -> bool:
    return norm(sub(wp.position, position)) < wp.acceptance_radius and abs(wrap_pi(wp.yaw - yaw)) < math.radians(
        wp.heading_tolerance_deg
    )


@dataclass
class WaypointGuidance:
    """Keeps the active waypoint; ``update`` returns the index of a waypoint accepted in this step, if any."""

    waypoints: tuple[Waypoint, ...]
    active: int = 0

    def update(self, position: Vec3, yaw: float) -> int | None:
        if self.active >= len(self.waypoints):
            return None
        if reached(self.waypoints[self.active], position, yaw):
            done = self.active
            self.active += 1
            return done
        return None

    @property
    def target(self) -> Waypoint | None:
        """The waypoint to fly to: the active one, or the last one once all are accepted."""
        if not self.waypoints:
            return None
        return self.waypoints[min(self.active, len(self.waypoints) - 1)]

    @property
    def finished(self) -> bool:
        return self.active >= len(self.waypoints)

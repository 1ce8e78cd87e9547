"""Waypoint guidance (docs/vehicle-model.md §3), in NED with yaw.

A waypoint is accepted when the vehicle is within ``acceptance_radius`` of it and its heading is within
``heading_tolerance_deg`` (compared on the circle, unlike IMAV-M); the next waypoint becomes active at once and the
last one is held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import Vec3, norm, sub
from autopilot.common.rotations import wrap_pi

WAYPOINT, LAND, RTL, ACTION, JUMP = "waypoint", "land", "rtl", "action", "jump"
ROI, ROI_NONE = "roi", "roi_none"  # Waypoint.action of DO_SET_ROI_LOCATION / DO_SET_ROI_NONE
TAKEOFF = "takeoff"  # Waypoint.action of a NAV_TAKEOFF item (a WAYPOINT climbed at the take-off rate)
DISARM, FORCE_DISARM = "disarm", "force_disarm"  # ACTION of a COMPONENT_ARM_DISARM item with param1 0
SET_ACTUATOR = "set_actuator"  # ACTION of a DO_SET_ACTUATOR item (Waypoint.actuators)
MAX_JUMPS_PER_STEP = 10  # PX4: "DO JUMP is cycling, giving up" after 10 jumps without a navigation item
INTERNAL_SEQ = -2  # seq of a waypoint a mission conversion adds: not a mission item, never reported


@python_class
@dataclass(frozen=True)
class Waypoint:
    position: Vec3  # NED, m
    yaw: float  # rad, NED yaw (clockwise from north); NaN: any heading, keep the current one
    acceptance_radius: float = 0.5  # m
    heading_tolerance_deg: float = 5.0
    hold_time: float = 0.0  # s to stay once reached, before the next item
    kind: str = WAYPOINT  # WAYPOINT; LAND or RTL end the mission with that mode; ACTION is passed at once;
    #                       JUMP (DO_JUMP) moves to ``jump_to`` ``repeat`` times, then on, never reported
    seq: int = -1  # mission item this comes from (MISSION_ITEM_REACHED), -1 for local missions
    speed: float = math.nan  # ACTION items: a new horizontal speed limit, m/s (DO_CHANGE_SPEED)
    jump_to: int = -1  # JUMP: index of the waypoint to go back (or on) to
    repeat: int = 0  # JUMP: how many times
    action: str = ""  # ACTION: ROI or ROI_NONE (the commander's region of interest), DISARM, else nothing
    roi: Vec3 | None = None  # ACTION with ROI: the point NaN-yaw items face, NED
    note: str = ""  # ACTION: a status text for the ground station when passed (said once per mission)
    actuators: tuple[float, ...] = ()  # SET_ACTUATOR: the six actuator-set values, NaN unchanged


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
    jumps: dict[int, int] = field(default_factory=dict)  # JUMP index → jumps done (PX4's do_jump_current_count)

    def _jump(self) -> None:
        """Leave the JUMP waypoints at ``active``: back to their target while repeats are left, else on."""
        hops = 0
        while self.active < len(self.waypoints) and self.waypoints[self.active].kind == JUMP:
            wp = self.waypoints[self.active]
            done = self.jumps.get(self.active, 0)
            if done < wp.repeat and hops < MAX_JUMPS_PER_STEP:
                self.jumps[self.active] = done + 1
                self.active = wp.jump_to
                hops += 1
            else:
                self.active += 1

    def update(self, position: Vec3, yaw: float, t: float = 0.0) -> int | None:
        self._jump()
        if self.active >= len(self.waypoints):
            return None
        wp = self.waypoints[self.active]
        if self.reached_at is None and reached(wp, position, yaw):
            self.reached_at = t
        if self.reached_at is not None and t - self.reached_at >= wp.hold_time:
            done = self.active
            self.active += 1
            self.reached_at = None
            self._jump()
            return done
        return None

    def restart(self, waypoints: tuple[Waypoint, ...], active: int = 0, keep_jumps: bool = False) -> None:
        """A new mission (or a new current item: ``keep_jumps``, the DO_JUMP counts stay) replaces the old one."""
        self.waypoints = waypoints
        self.active = active
        self.reached_at = None
        if not keep_jumps:
            self.jumps = {}

    @property
    def target(self) -> Waypoint | None:
        """The waypoint to fly to: the active one, or the last one once all are accepted."""
        if not self.waypoints:
            return None
        return self.waypoints[min(self.active, len(self.waypoints) - 1)]

    @property
    def finished(self) -> bool:
        return self.active >= len(self.waypoints)

"""MISSION: fly the waypoints (guidance); the last one is held when all are accepted. A LAND item is flown in
MISSION mode and counts as reached on touchdown, an RTL item ends the mission in RTL mode (as PX4)."""

from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.modes import Mode
from autopilot.control import guidance
from autopilot.control.envelope import leg_direction
from autopilot.control.guidance import INTERNAL_SEQ, JUMP, LAND, ROI, ROI_NONE, RTL, TAKEOFF, WAYPOINT, Waypoint
from autopilot.modes.base import Setpoint, Task, TaskContext, TaskInput
from autopilot.modes.descent import Descent


class MissionProgress(NamedTuple):
    started: bool  # MISSION mode was entered since the mission was loaded
    finished: bool  # every waypoint done
    next_seq: int | None  # the mission item flown to (an internal waypoint reports the item it leads to)


class MissionTask(Task):
    def __init__(self, ctx: TaskContext) -> None:
        super().__init__(ctx)
        self.guidance = ctx.guidance
        self.started = False  # MISSION mode was entered since the mission was loaded
        self.roi: Vec3 | None = None  # a mission's DO_SET_ROI_LOCATION: NaN-yaw items face it
        self.noted: set[int] = set()  # mission items whose "acts on nothing" text was said
        self.landing_seq: int | None = None  # seq of the mission's LAND item while it is being flown
        self.leg: tuple[int, Vec3] | None = None  # (guidance index, start) of the leg flown
        self.descent = Descent()

    @property
    def landing(self) -> bool:
        return self.landing_seq is not None

    def next_seq(self) -> int | None:
        """The mission item flown to (an internal waypoint reports the item it leads to)."""
        g = self.guidance
        return next((w.seq for w in g.waypoints[g.active :] if w.seq >= 0 and w.kind != JUMP), None)

    def load(self, waypoints: tuple[Waypoint, ...], index: int, new: bool, active: bool) -> None:
        """Replace the mission (``new``) or move its current item to ``index``; ``active``: in MISSION mode."""
        self.guidance.restart(waypoints, index, keep_jumps=not new)
        self.landing_seq = None  # a landing in progress belongs to the old mission or the old current item
        if new:
            self.out.reached.clear()
            self.out.speed_request = None
            self.roi = None
            self.noted.clear()
            self.started = active  # an upload in MISSION mode is flown at once

    def activate(self, v: TaskInput) -> None:
        super().activate(v)
        g = self.guidance
        if g.finished and v.on_ground:
            g.restart(g.waypoints, 0)  # flown and landed: fly it again, as PX4 does
            self.out.reached.clear()
            self.roi = None
        self.started = True
        self.landing_seq = None
        self.leg = None

    def touchdown(self) -> None:
        if self.landing_seq is not None:
            self.out.reached.append(self.landing_seq)
            self.guidance.active = len(self.guidance.waypoints)
            self.out.events.append("mission finished: landed")

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        g = self.guidance
        self._advance(t, v)
        wp = g.target
        if wp is not None and wp.kind == LAND and not g.finished and self.landing_seq is None:
            if not v.airborne:  # already on the ground: nothing to fly
                g.active = len(g.waypoints)
                self.out.reached.append(wp.seq)
                return self.hold()
            self.landing_seq = wp.seq
            self.anchor = v.position if math.isnan(wp.position[0]) else wp.position
        if self.landing_seq is not None:  # descending, or landed and waiting for the disarm
            self.descent.regained(v)  # a landing item keeps its own point
            return self.descent.setpoint(self.config(), v, (self.anchor[0], self.anchor[1]), self.yaw)
        if wp is None:
            return self.hold()
        if wp.kind == RTL and not g.finished:
            # the mission ends in RTL mode; the item counts as reached when it is entered
            g.active = len(g.waypoints)
            self.out.reached.append(wp.seq)
            self.out.switch = (Mode.RTL, v)
            return self.hold()
        yaw = self._yaw(wp, v.position)  # before the leg moves on: MPC_YAW_MODE 3 faces along the leg flown so far
        leg = self._leg_start(v.position)
        through = self._through(wp, leg)
        return Setpoint(wp.position, ZERO3, yaw, leg_start=leg, takeoff=wp.action == TAKEOFF, through=through)

    def _through(self, wp: Waypoint, leg: Vec3) -> float:
        """How much of the cruise speed a fly-through waypoint keeps: cos of the turn onto the next leg (1 on a
        straight line, 0 from a right angle on), so the vehicle still slows into corners."""
        g = self.guidance
        if wp.kind != WAYPOINT or wp.hold_time > 0.0 or wp.action == TAKEOFF:
            return 0.0
        nxt = next((w for w in g.waypoints[g.active + 1 :] if w.kind != guidance.ACTION), None)
        if nxt is None or nxt.kind != WAYPOINT or nxt.action == TAKEOFF:
            return 0.0
        a = leg_direction(leg, wp.position)
        b = leg_direction(wp.position, nxt.position)
        if a is None or b is None:
            return 0.0
        return max(0.0, a[0] * b[0] + a[1] * b[1])

    def _advance(self, t: float, v: TaskInput) -> None:
        """Accept the active waypoint when reached (a LAND item is done on touchdown, not over its point)."""
        g = self.guidance
        landing_item = not g.finished and g.waypoints[g.active].kind == LAND
        done = None if landing_item else g.update(v.position, v.yaw, t)
        if done is None:
            return
        wp = g.waypoints[done]
        if wp.seq != INTERNAL_SEQ:
            self.out.reached.append(wp.seq if wp.seq >= 0 else done)
        if not math.isnan(wp.speed):
            self.out.speed_request = wp.speed
        self._act(wp)
        if g.finished:
            self.out.events.append("mission finished, holding")

    def _act(self, wp: Waypoint) -> None:
        """What a passed mission item does besides moving on: the region of interest, its status text (once)."""
        if wp.action == ROI:
            self.roi = wp.roi
        elif wp.action == ROI_NONE:
            self.roi = None
        elif wp.action in (guidance.DISARM, guidance.FORCE_DISARM):
            self.out.disarm = wp.action == guidance.FORCE_DISARM
        elif wp.action == guidance.SET_ACTUATOR:
            self.out.actuators = wp.actuators
        if wp.note and wp.seq not in self.noted:
            self.noted.add(wp.seq)
            self.out.events.append(wp.note)

    def _leg_start(self, position: Vec3) -> Vec3:
        """Where the leg to the active waypoint starts: the previous waypoint when the vehicle left it (within
        10 m: it was just accepted there), else where the vehicle was when the leg began (the first leg, a new
        current item, a jump, an item without a position), so a leg never pulls the vehicle back to a line it
        never flew."""
        g = self.guidance
        if self.leg is None or self.leg[0] != g.active:
            prev = g.waypoints[g.active - 1] if 0 < g.active <= len(g.waypoints) else None
            near = prev is not None and prev.kind == WAYPOINT and math.dist(prev.position, position) < 10.0
            self.leg = (g.active, prev.position if near and prev is not None else position)
        return self.leg[1]

    def _yaw(self, wp: Waypoint, position: Vec3) -> float:
        """The item's yaw; NaN: PX4's MPC_YAW_MODE 0 (its default), face the waypoint flown to, or the region of
        interest while one is set; within max(acceptance radius, 1 m) horizontally the heading is kept."""
        if not math.isnan(wp.yaw):
            return wp.yaw
        env = self.config().envelope
        mode = env.yaw_mode if env is not None else 0
        point = self.roi if self.roi is not None else (wp.position if wp.kind == WAYPOINT else None)
        if point is not None and self.roi is None and mode in (1, 2):  # towards / away from home
            point = (0.0, 0.0, 0.0)
        if point is None:
            return self.yaw
        dn, de = point[0] - position[0], point[1] - position[1]
        if mode == 2:
            dn, de = -dn, -de
        if mode == 3 and self.roi is None and self.leg is not None:  # along the leg flown
            dn, de = point[0] - self.leg[1][0], point[1] - self.leg[1][1]
        if math.hypot(dn, de) > max(min(wp.acceptance_radius, 1e3), 1.0):
            self.yaw = math.atan2(de, dn)
        return self.yaw

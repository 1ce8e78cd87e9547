"""RTL: climb to RTL_RETURN_ALT if lower, fly at that altitude to home or to the closest rally point if one is
nearer (PX4 navigator/rtl.cpp with RTL_TYPE 0), around the geofence's areas when the straight line would cross one
(PX4's geofence avoidance, autopilot/common/fence_path.py), descend to RTL_DESCEND_ALT and wait RTL_LAND_DELAY
with PX4's envelope, then LAND there."""

from __future__ import annotations

import enum
import math

from autopilot.common.fence_path import fence_path
from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.modes import Mode
from autopilot.modes.base import Setpoint, Task, TaskInput


class Phase(enum.Enum):
    CLIMB = enum.auto()  # up to the return altitude over the entry point
    RETURN = enum.auto()  # at the return altitude to the destination
    DESCEND = enum.auto()  # over the destination, down to RTL_DESCEND_ALT (PX4's envelope only)


# RTL_TYPE values whose destination is a rally point only, home when there is none (PX4 rtl_params.yaml: 1 "closest
# safe point other than home", 5 "rally points only"); the mission-path types 2 and 4 fly direct here
RALLY_ONLY_TYPES = (1, 5)


def rtl_destination(
    position: Vec3, rally_points: tuple[Vec3, ...], rtl_type: int = 0
) -> tuple[tuple[float, float], bool]:
    """Where RTL goes: home (the origin) or the closest rally point when it is nearer, horizontally (PX4 RTL_TYPE 0,
    "closest safe point"; 6 without a battery-time verdict, the same), or the closest rally point whatever home's
    distance for the RTL_TYPE values of ``RALLY_ONLY_TYPES``; True when it is a rally point."""
    best, rally = (0.0, 0.0), False
    d_best = math.inf if rally_points and rtl_type in RALLY_ONLY_TYPES else math.hypot(position[0], position[1])
    for r in rally_points:
        d = math.hypot(position[0] - r[0], position[1] - r[1])
        if d < d_best:
            best, rally, d_best = (r[0], r[1]), True, d
    return best, rally


VIA_RADIUS = 3.0  # m: a corner of the return path is passed within this (the destination keeps reached_radius)


class RtlTask(Task):
    def activate(self, v: TaskInput) -> None:
        super().activate(v)
        p = self.config().commander
        self.phase = Phase.CLIMB
        self.z = min(v.ground_z - p.rtl_altitude, v.position[2])  # NED z of the return leg
        self.xy, self.rally = rtl_destination(v.position, v.rally_points, p.rtl_type)
        self.leg: Vec3 = ZERO3  # where the return leg started
        self.via: list[tuple[float, float]] = []  # the corners of the return path still ahead
        self.wait: float | None = None  # when it reached RTL_DESCEND_ALT over the destination

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        p, e = self.config().commander, self.config().envelope
        pos = v.position
        if self.phase is Phase.CLIMB:
            if abs(pos[2] - self.z) >= p.reached_altitude:
                return Setpoint((self.anchor[0], self.anchor[1], self.z), ZERO3, self.yaw)
            self.phase, self.leg = Phase.RETURN, pos
            self.via = fence_path(v.fence, (pos[0], pos[1]), self.xy)[:-1]
            return Setpoint((self.anchor[0], self.anchor[1], self.z), ZERO3, self.yaw)
        if self.phase is Phase.RETURN and self.via:
            vx, vy = self.via[0]
            if math.hypot(pos[0] - vx, pos[1] - vy) < VIA_RADIUS:
                self.via.pop(0)
                self.leg = pos
            else:
                return Setpoint((vx, vy, self.z), ZERO3, self.yaw, leg_start=self.leg)
        x, y = self.xy
        if (self.phase is Phase.RETURN or e is None) and math.hypot(pos[0] - x, pos[1] - y) < p.reached_radius:
            if e is None or v.ground_z - pos[2] <= e.rtl_descend_alt + p.reached_altitude:
                self._land(v)
                return Setpoint((x, y, self.z), ZERO3, self.yaw, leg_start=self.leg)
            self.phase = Phase.DESCEND
        if self.phase is Phase.DESCEND and e is not None:
            z = v.ground_z - e.rtl_descend_alt
            if self.wait is None and abs(pos[2] - z) < p.reached_altitude:
                self.wait = t
            if self.wait is not None and 0 <= e.rtl_land_delay <= t - self.wait:
                self._land(v)
            return Setpoint((x, y, z), ZERO3, self.yaw)
        return Setpoint((x, y, self.z), ZERO3, self.yaw, leg_start=self.leg)

    def _land(self, v: TaskInput) -> None:
        x, y = self.xy
        self.out.switch = (Mode.LAND, v.at((x, y, v.position[2]), self.yaw))
        self.out.events.append("rally point reached, landing" if self.rally else "home reached, landing")

"""HOLD (PX4 AUTO_LOITER): hold the position and yaw captured on entry; armed on the ground it idles."""

from __future__ import annotations

import math

from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.modes.base import Setpoint, Task, TaskInput


class HoldTask(Task):
    leg: Vec3 | None = None  # start of a DO_REPOSITION's leg

    def activate(self, v: TaskInput) -> None:
        super().activate(v)
        self.leg = None

    def reposition(self, target: Vec3, yaw: float, start: Vec3) -> None:
        """Fly from ``start`` to ``target`` and hold there (DO_REPOSITION); NaN ``yaw`` keeps the heading."""
        self.anchor = target
        self.leg = start
        if not math.isnan(yaw):
            self.yaw = yaw

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        if not v.airborne:
            return Setpoint(v.position, ZERO3, v.yaw, idle=True)
        return Setpoint(self.anchor, ZERO3, self.yaw, leg_start=self.leg)

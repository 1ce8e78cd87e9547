"""TAKEOFF: climb to the take-off altitude above the take-off point, then HOLD there."""

from __future__ import annotations

from autopilot.common.linalg3 import ZERO3
from autopilot.common.modes import Mode
from autopilot.modes.base import Setpoint, Task, TaskInput


class TakeoffTask(Task):
    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        # MIS_TAKEOFF_ALT, which a takeoff command sets too
        target = (self.anchor[0], self.anchor[1], v.ground_z - self.config().commander.takeoff_altitude)
        if abs(v.position[2] - target[2]) < self.config().commander.reached_altitude:
            self.out.switch = (Mode.HOLD, v.at(target, self.yaw))
            self.out.events.append("takeoff complete")
        return Setpoint(target, ZERO3, self.yaw)

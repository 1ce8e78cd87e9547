"""LAND: descend over the position captured on entry (the commander disarms after COM_DISARM_LAND)."""

from __future__ import annotations

from autopilot.modes.base import Setpoint, Task, TaskContext, TaskInput
from autopilot.modes.descent import Descent


class LandTask(Task):
    @property
    def landing(self) -> bool:
        return True

    def __init__(self, ctx: TaskContext) -> None:
        super().__init__(ctx)
        self.descent = Descent()

    def activate(self, v: TaskInput) -> None:
        super().activate(v)
        self.descent = Descent()

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        if self.descent.regained(v):
            # PX4 leaves Descend for Land, which lands where the vehicle is, not where the landing began
            self.anchor = v.position
        return self.descent.setpoint(self.config(), v, (self.anchor[0], self.anchor[1]), self.yaw)

"""The landing descent LAND and a mission's landing item share (a helper of tasks, not a task)."""

from __future__ import annotations

from autopilot.control.envelope import landing_speed
from autopilot.modes.base import Config, Setpoint, TaskInput


class Descent:
    def __init__(self) -> None:
        self.blind = False  # flying PX4's Descend: no horizontal position

    def setpoint(self, cfg: Config, v: TaskInput, anchor: tuple[float, float], yaw: float) -> Setpoint:
        """Descend over ``anchor``: at MPC_LAND_SPEED, or with PX4's envelope by its height profile. With no
        horizontal position, level wherever the vehicle is (PX4's Descend, FlightTaskDescend: no horizontal
        setpoint, the land speed)."""
        speed = cfg.commander.land_speed
        if cfg.envelope is not None:
            speed = landing_speed(v.ground_z - v.position[2], cfg.envelope, speed)
        if not v.position_valid:
            self.blind = True
            return Setpoint(v.position, (v.velocity[0], v.velocity[1], speed), yaw, level=True)
        return Setpoint((anchor[0], anchor[1], v.position[2]), (0.0, 0.0, speed), yaw)

    def regained(self, v: TaskInput) -> bool:
        """The position is back after a blind descent (once)."""
        if self.blind and v.position_valid:
            self.blind = False
            return True
        return False

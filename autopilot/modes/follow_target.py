"""FOLLOW_TARGET: follow the FOLLOW_TARGET stream's target (autopilot/control/follow.py); without one, hold."""

from __future__ import annotations

from autopilot.control import follow
from autopilot.modes.base import Setpoint, Task, TaskInput


class FollowTargetTask(Task):
    def activate(self, v: TaskInput) -> None:
        super().activate(v)
        self.state: follow.FollowState | None = None  # while following a target
        self.entry_z = v.position[2]  # its 2D altitude keeps at least this height

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        est, fp = v.target, self.config().commander.follow
        if est is None:
            if self.state is not None:  # just lost: hold here, as PX4 does
                self.state = None
                self.capture(v.position, v.yaw)
            return self.hold()
        if self.state is None:
            self.state = follow.start(est, t, v.position, fp)
            dt = 0.0  # the follower's trajectory starts now
        f = follow.setpoint(fp, est, t, dt, v.position, self.yaw, self.entry_z, 0.0, self.state)
        self.state = f.state
        self.yaw = f.yaw
        return Setpoint(f.position, f.velocity, f.yaw)

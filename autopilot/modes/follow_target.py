"""FOLLOW_TARGET: follow the FOLLOW_TARGET stream's target (autopilot/control/follow.py), the sticks adjusting
height, distance and angle; without a target, hold."""

from __future__ import annotations

import math

from autopilot.control import follow
from autopilot.control.sticks import expo_deadzone
from autopilot.modes.base import Setpoint, Task, TaskInput


class FollowTargetTask(Task):
    def activate(self, v: TaskInput) -> None:
        super().activate(v)
        self.state: follow.FollowState | None = None  # while following a target
        self.entry_z = v.position[2]  # its 2D altitude keeps at least this height
        self.tuning = follow.Tuning()  # the sticks' changes, kept while the mode lasts
        self.z_sp: float | None = None  # the last setpoint's NED z

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        est, fp = v.target, self.config().commander.follow
        if est is None:
            if self.state is not None:  # just lost: hold here, as PX4 does
                self.state = None
                self.capture(v.position, v.yaw)
            return self.hold()
        fp = follow.tuned(fp, self.tuning)
        if self.state is None:
            self.state = follow.start(est, t, v.position, fp)
            dt = 0.0  # the follower's trajectory starts now
        before = self.tuning
        if v.sticks is not None and self.z_sp is not None and dt > 0.0:
            self._adjust(fp, est.at(t), dt, v)
            fp = follow.tuned(self.config().commander.follow, self.tuning)
        f = follow.setpoint(fp, est, t, dt, v.position, self.yaw, self.entry_z, 0.0, self.state)
        self.state = f.state
        self.yaw = f.yaw
        self.z_sp = f.position[2]
        vel = f.velocity
        if dt > 0.0 and self.tuning != before and f.position[:2] != v.position[:2]:
            # the setting's own rate of change fed forward, so the vehicle keeps up with the sticks
            dh, dd, da = ((a - b) / dt for a, b in zip(self.tuning, before, strict=True))
            a = f.state.orbit_angle
            vel = (
                vel[0] + dd * math.cos(a) - fp.distance * da * math.sin(a),
                vel[1] + dd * math.sin(a) + fp.distance * da * math.cos(a),
                vel[2] - dh,
            )
        return Setpoint(f.position, vel, f.yaw)

    def _adjust(self, fp: follow.FollowParams, target: tuple[float, float, float], dt: float, v: TaskInput) -> None:
        s, law = v.sticks, self.config().commander.sticks
        assert s is not None and self.state is not None and self.z_sp is not None
        dn, de = v.position[0] - target[0], v.position[1] - target[1]
        self.tuning = follow.adjust(
            self.tuning,
            fp,
            expo_deadzone(s.throttle, law.z_expo, law.hold_deadzone),
            expo_deadzone(s.pitch, law.xy_expo, law.hold_deadzone),
            expo_deadzone(s.roll, law.xy_expo, law.hold_deadzone),
            dt,
            self.z_sp - v.position[2],
            fp.distance - math.hypot(dn, de),
            self.state.orbit_angle - math.atan2(de, dn),
        )

"""OFFBOARD: fly the newest offboard setpoint (autopilot/mavlink/offboard_service.py checks it); attitude targets
bypass the position loop, position and velocity targets feed it."""

from __future__ import annotations

import math
from dataclasses import replace

from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.rotations import wrap_pi
from autopilot.modes.base import OffboardTarget, Setpoint, Task, TaskInput


class OffboardTask(Task):
    source: OffboardTarget | None = None  # the target as it arrived, and as resolved (see _resolve)
    local: OffboardTarget | None = None

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        o = v.offboard
        if o is None:  # the stream stopped between two checks: hold
            return self.hold()
        if o.position is None and (o.attitude is not None or o.thrust is not None or o.rates != ZERO3):
            return Setpoint(v.position, ZERO3, v.yaw, offboard=o)
        o = self._resolve(o, v.position, v.yaw)
        if o.yaw is not None:
            self.yaw = o.yaw
        elif o.yaw_rate is not None:  # integrated on the controller's clock, as PX4 integrates yawspeed
            self.yaw = wrap_pi(self.yaw + o.yaw_rate * dt)
        return Setpoint(o.position if o.position is not None else v.position, o.velocity, self.yaw)

    def _resolve(self, o: OffboardTarget, position: Vec3, yaw: float) -> OffboardTarget:
        """A body-frame or offset target in local NED, resolved once, at the vehicle's yaw and position when the
        task first sees it (PX4 rotates a BODY_NED setpoint on arrival)."""
        if not (o.body or o.offset):
            return o
        if o is not self.source:
            c, s = math.cos(yaw), math.sin(yaw)

            def turn(w: Vec3) -> Vec3:
                return (c * w[0] - s * w[1], s * w[0] + c * w[1], w[2]) if o.body else w

            pos = o.position
            if pos is not None:
                d = turn(pos)
                pos = (position[0] + d[0], position[1] + d[1], position[2] + d[2]) if o.offset else d
            self.source = o
            self.local = replace(o, position=pos, velocity=turn(o.velocity), body=False, offset=False)
        assert self.local is not None
        return self.local

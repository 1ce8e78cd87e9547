"""ORBIT: circle a centre (DO_ORBIT; setpoints from autopilot/control/orbit.py)."""

from __future__ import annotations

import math

from autopilot.control import orbit
from autopilot.modes.base import Setpoint, Task, TaskInput


class OrbitTask(Task):
    circle: orbit.Orbit | None = None  # the orbit flown

    def activate(self, v: TaskInput) -> None:
        """PX4 FlightTaskOrbit::activate: 1 m around the vehicle's position at 1 m/s."""
        super().activate(v)
        p = self.config().commander.orbit
        r, vel = orbit.sanitize(orbit.RADIUS_MIN, orbit.DEFAULT_VELOCITY, p.radius_max)
        self.circle = orbit.Orbit(v.position, r, vel, p.yaw_mode, v.yaw)

    def apply(
        self,
        center: tuple[float, float] | None,
        z: float,
        radius: float,
        velocity: float,
        yaw_behaviour: float,
        yaw: float,
    ) -> str:
        """DO_ORBIT's parameters, as PX4's FlightTaskOrbit::applyCommandParameters: NaN radius, velocity, yaw
        behaviour, centre (north, east) or altitude (NED z) keep the current value; a radius's sign is the
        direction (> 0 clockwise). Returns what was clipped, if anything."""
        assert self.circle is not None
        o = self.circle
        clockwise = o.velocity > 0
        r, v = o.radius, abs(o.velocity)
        if math.isfinite(radius):
            clockwise = radius > 0
            r = abs(radius)
        if math.isfinite(velocity):
            v = velocity
        r2, v2 = orbit.sanitize(r, v if clockwise else -v, self.config().commander.orbit.radius_max)
        c = o.center
        if center is not None:
            c = (center[0], center[1], c[2])
        if math.isfinite(z):
            c = (c[0], c[1], z)
        behaviour = int(yaw_behaviour) if math.isfinite(yaw_behaviour) else o.yaw_behaviour
        self.circle = orbit.Orbit(c, r2, v2, behaviour, yaw)
        notes = []
        if r2 != r:
            notes.append(f"radius {r2:g} m")
        if abs(v2) != abs(v):
            notes.append(f"speed {abs(v2):.2f} m/s")
        return ("orbit: " + ", ".join(notes) + " (limits)") if notes else "orbit"

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        if self.circle is None:
            return self.hold()
        osp = orbit.setpoint(self.circle, v.position, v.yaw)
        return Setpoint(osp.position, osp.velocity, osp.yaw, acceleration=osp.acceleration)

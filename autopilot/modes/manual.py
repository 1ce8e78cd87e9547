"""POSCTL and ALTCTL, flown with MANUAL_CONTROL sticks (PX4 FlightTaskManualAcceleration, FlightTaskManualPosition
and FlightTaskManualAltitude with the stick law of autopilot/control/sticks.py): velocity from the sticks, position
locked once the sticks are centred and the velocity setpoint has braked to zero (MPC_POS_MODE 4) or the speed is
below MPC_HOLD_MAX_XY (mode 0), altitude locked below MPC_HOLD_MAX_Z; in ALTCTL the pitch/roll sticks set the tilt
and nothing holds the horizontal position. Armed on the ground they idle until the throttle passes 65 %."""

from __future__ import annotations

import math

from autopilot.common.geo import GRAVITY
from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.control import sticks as stick_law
from autopilot.control.sticks import CENTRED, StickParams, Sticks
from autopilot.modes.base import Setpoint, Task, TaskInput


class PositionTask(Task):
    """POSCTL: the sticks fly velocities and the position holds when they are centred."""

    def activate(self, v: TaskInput) -> None:
        """PX4 FlightTaskManualAltitude/Position::activate: hold where the switch happened."""
        super().activate(v)
        self.xy_lock: tuple[float, float] | None = (v.position[0], v.position[1])  # None: flying the sticks
        self.z_lock: float | None = v.position[2]  # None: climbing or descending
        self.yawing = False  # the yaw stick is turning the heading
        self.accel = stick_law.acceleration_start((v.velocity[0], v.velocity[1]))  # MPC_POS_MODE 4's state

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        law = self.config().commander.sticks
        s = v.sticks if v.sticks is not None else CENTRED
        pos, vel = v.position, v.velocity
        if not v.airborne and not stick_law.wants_takeoff(s):
            # armed on the ground: idle until the throttle asks for a take-off (PX4 _checkTakeoff)
            self.xy_lock, self.z_lock, self.yaw = (pos[0], pos[1]), pos[2], v.yaw
            self.accel = stick_law.acceleration_start((0.0, 0.0))
            return Setpoint(pos, ZERO3, v.yaw, idle=True)
        self._turn(s, law, dt, v.yaw)
        xy, vxy, accel = self._horizontal(s, law, dt, pos, vel)
        vz = stick_law.climb_velocity(s, law)
        if vz != 0.0:
            self.z_lock = None
        elif self.z_lock is None and abs(vel[2]) < law.hold_max_z:
            self.z_lock = pos[2]
        z = self.z_lock if self.z_lock is not None else pos[2]
        return Setpoint((xy[0], xy[1], z), (vxy[0], vxy[1], vz), self.yaw, acceleration=accel)

    def _turn(self, s: Sticks, law: StickParams, dt: float, yaw: float) -> None:
        self.yaw, self.yawing = stick_law.turn_yaw(self.yaw, self.yawing, stick_law.yaw_rate(s, law), dt, yaw)

    def _horizontal(self, s: Sticks, law: StickParams, dt: float, pos: Vec3, vel: Vec3):
        """(position, velocity, acceleration feed-forward) horizontally."""
        here = (pos[0], pos[1])
        if law.pos_mode == stick_law.POS_MODE_ACCELERATION:
            # PX4's default (FlightTaskManualAcceleration): the position locks as soon as the braked velocity
            # setpoint is zero, and opens again when the sticks move it (StickAccelerationXY::lockPosition)
            self.accel, (an, ae) = stick_law.acceleration_step(self.accel, s, law, self.yaw, dt, GRAVITY)
            vxy = self.accel.velocity
            moving = vxy[0] ** 2 + vxy[1] ** 2 > 1e-7
            if not moving and self.xy_lock is None:
                self.xy_lock = here
            elif moving:
                self.xy_lock = None
            return (self.xy_lock if self.xy_lock is not None else here), vxy, (an, ae, 0.0)
        # MPC_POS_MODE 0, FlightTaskManualPosition
        vn, ve = stick_law.horizontal_velocity(s, law, self.yaw)
        if vn != 0.0 or ve != 0.0:
            self.xy_lock = None
        elif self.xy_lock is None and math.hypot(vel[0], vel[1]) < law.hold_max_xy:
            self.xy_lock = here
        # centred and still fast: velocity 0 at the current position, i.e. brake
        return (self.xy_lock if self.xy_lock is not None else here), (vn, ve), ZERO3


class AltitudeTask(PositionTask):
    """ALTCTL: the pitch/roll sticks set the tilt, the altitude holds; nothing holds the horizontal position."""

    def _horizontal(self, s: Sticks, law: StickParams, dt: float, pos: Vec3, vel: Vec3):
        an, ae = stick_law.tilt_acceleration(s, law, self.yaw, GRAVITY)
        # position and velocity setpoints equal to the state: the loop adds no horizontal correction
        return (pos[0], pos[1]), (vel[0], vel[1]), (an, ae, 0.0)

"""STABILIZED (and MANUAL, which a PX4 multicopter flies as stabilized) and ACRO: the pilot flies the attitude loop
with MANUAL_CONTROL sticks, through the stick laws of autopilot/control/attitude_sticks.py.

Both hand the flight controller an attitude setpoint that bypasses the position loop (the same path as an
offboard attitude target): STABILIZED the stick's tilt turned to the yaw setpoint, with the throttle curve's
collective; ACRO no attitude, only the stick's body rates, which the attitude reference model integrates into
the attitude the ASMC tracks, and the throttle passed through. Nothing holds the altitude or the position.

On the ground the rotors idle until the throttle asks for more than the hover thrust (PX4 spins them at the
asked collective; here a collective that cannot lift the vehicle is not flown against the ground).
"""

from __future__ import annotations

from autopilot.common.rotations import dcm_from_quat
from autopilot.control import attitude_sticks as law
from autopilot.control import sticks as stick_law
from autopilot.control.sticks import CENTRED, Sticks
from autopilot.modes.base import OffboardTarget, Setpoint, Task, TaskInput


class _AttitudeTask(Task):
    """What STABILIZED and ACRO share: the sticks (centred while there are none), the hover thrust, the idle."""

    def activate(self, v: TaskInput) -> None:
        super().activate(v)
        self.yawing = False

    def _sticks(self, v: TaskInput) -> Sticks:
        return v.sticks if v.sticks is not None else CENTRED

    def _hover(self) -> float:
        af = self.config().airframe
        return af.hover_thrust / af.max_collective_thrust

    def _idle(self, v: TaskInput, thrust: float) -> Setpoint | None:
        """Armed on the ground with a collective that cannot lift the vehicle: idle, heading captured."""
        if v.airborne or thrust > self._hover():
            return None
        self.yaw, self.yawing = v.yaw, False
        return Setpoint(v.position, v.velocity, v.yaw, idle=True)


class StabilizedTask(_AttitudeTask):
    """STABILIZED and MANUAL: tilt linear in the pitch/roll sticks, yaw rate from the yaw stick (the heading
    locks where it is released), the collective from the throttle curve."""

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        cfg = self.config().commander
        s = self._sticks(v)
        thrust = law.throttle_curve(s.throttle, cfg.sticks.attitude, self._hover(), v.on_ground)
        idle = self._idle(v, thrust)
        if idle is not None:
            return idle
        rate = stick_law.yaw_rate(s, cfg.sticks)
        self.yaw, self.yawing = stick_law.turn_yaw(self.yaw, self.yawing, rate, dt, v.yaw)
        q = law.stabilized_attitude(s, cfg.sticks.tilt_max, self.yaw)
        d = dcm_from_quat(q)  # the yaw rate fed forward about world z, in the setpoint's body axes
        ff = (rate * d[2], rate * d[5], rate * d[8])
        return Setpoint(v.position, v.velocity, self.yaw, offboard=OffboardTarget(attitude=q, rates=ff, thrust=thrust))


class AcroTask(_AttitudeTask):
    """ACRO: body rates from the sticks (superexpo), the collective from the throttle stick; the attitude the
    reference model integrates from those rates holds when the sticks are centred."""

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        s = self._sticks(v)
        thrust = law.acro_thrust(s)
        idle = self._idle(v, thrust)
        if idle is not None:
            return idle
        rates = law.acro_rates(s, self.config().commander.sticks.attitude)
        return Setpoint(v.position, v.velocity, v.yaw, offboard=OffboardTarget(rates=rates, thrust=thrust))

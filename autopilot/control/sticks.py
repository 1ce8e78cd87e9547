"""Stick law of PX4's manual position and altitude modes: normalised sticks to velocity, climb rate, yaw rate
and tilt (docs/px4-compatibility.md §10).

As PX4's flight_mode_manager/tasks/Utility/Sticks.cpp, each stick gets a deadzone and then an expo curve
(mathlib ``expo_deadzone``, deadzone MPC_HOLD_DZ for every axis). FlightTaskManualPosition scales the pitch/roll
pair, limited to unit length, by MPC_VEL_MANUAL and turns it into the heading frame; FlightTaskManualAltitude
scales the zero-centred throttle by MPC_Z_VEL_MAX_UP / MPC_Z_VEL_MAX_DN; StickYaw scales yaw by MPC_MAN_Y_MAX;
StickTiltXY maps the raw pitch/roll pair (no expo, no deadzone) to a horizontal acceleration of
tan(MPC_MAN_TILT_MAX) g at full deflection. Pure functions, no state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

TAKEOFF_THROTTLE = 0.3  # zero-centred throttle above which the manual modes take off (65 % stick), PX4 _checkTakeoff


@dataclass(frozen=True)
class StickParams:
    """PX4's parameters, with PX4 SITL's defaults (mc_pos_control's multicopter_position_mode_params)."""

    hold_deadzone: float = 0.1  # MPC_HOLD_DZ: deadzone of every stick, fraction of full deflection
    xy_expo: float = 0.6  # MPC_XY_MAN_EXPO
    z_expo: float = 0.6  # MPC_Z_MAN_EXPO
    yaw_expo: float = 0.6  # MPC_YAW_EXPO
    vel_manual: float = 10.0  # MPC_VEL_MANUAL, m/s at full pitch/roll in position mode
    z_vel_max_up: float = 3.0  # MPC_Z_VEL_MAX_UP, m/s at full throttle
    z_vel_max_dn: float = 1.5  # MPC_Z_VEL_MAX_DN, m/s at zero throttle
    yaw_rate_max: float = 150.0  # MPC_MAN_Y_MAX, deg/s at full yaw stick
    tilt_max: float = 35.0  # MPC_MAN_TILT_MAX, deg at full pitch/roll in altitude mode
    hold_max_xy: float = 0.8  # MPC_HOLD_MAX_XY, m/s: below this with centred sticks the position is locked
    hold_max_z: float = 0.6  # MPC_HOLD_MAX_Z, m/s: the same for the altitude


class Sticks(NamedTuple):
    """One MANUAL_CONTROL input, normalised as PX4's manual_control_setpoint: all in [-1, 1]."""

    pitch: float  # x: forward positive
    roll: float  # y: right positive
    throttle: float  # z mapped from [0, 1000] to [-1, 1]: 0 is the centre (hold altitude)
    yaw: float  # r: clockwise positive

    @property
    def finite(self) -> bool:
        return all(math.isfinite(v) for v in self)


CENTRED = Sticks(0.0, 0.0, 0.0, 0.0)


def _clip1(x: float) -> float:
    return max(-1.0, min(1.0, x))


def deadzone(x: float, dz: float) -> float:
    """PX4 math::deadzone: zero inside ±dz, then linear so that ±1 still maps to ±1."""
    x = _clip1(x)
    dz = max(0.0, min(0.99, dz))
    if abs(x) <= dz:
        return 0.0
    return (x - math.copysign(dz, x)) / (1.0 - dz)


def expo(x: float, e: float) -> float:
    """PX4 math::expo: (1 − e) x + e x³ on the clipped input, e in [0, 1]."""
    x = _clip1(x)
    e = max(0.0, min(1.0, e))
    return (1.0 - e) * x + e * x * x * x


def expo_deadzone(x: float, e: float, dz: float) -> float:
    return expo(deadzone(x, dz), e)


def _heading(n: float, e: float, yaw: float) -> tuple[float, float]:
    """A stick pair (forward, right) turned from the heading frame into NED north/east."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * n - s * e, s * n + c * e


def _unit_limited(a: float, b: float) -> tuple[float, float]:
    length = math.hypot(a, b)
    return (a / length, b / length) if length > 1.0 else (a, b)


def horizontal_velocity(s: Sticks, p: StickParams, yaw: float) -> tuple[float, float]:
    """Position mode: the NED north/east velocity setpoint, m/s (FlightTaskManualPosition::_scaleSticks)."""
    fwd = expo_deadzone(s.pitch, p.xy_expo, p.hold_deadzone)
    right = expo_deadzone(s.roll, p.xy_expo, p.hold_deadzone)
    fwd, right = _unit_limited(fwd, right)
    return _heading(fwd * p.vel_manual, right * p.vel_manual, yaw)


def climb_velocity(s: Sticks, p: StickParams) -> float:
    """The NED down velocity setpoint, m/s (negative: climb; FlightTaskManualAltitude::_scaleSticks)."""
    vmax = p.z_vel_max_dn if s.throttle < 0.0 else p.z_vel_max_up
    return -vmax * expo_deadzone(s.throttle, p.z_expo, p.hold_deadzone)


def yaw_rate(s: Sticks, p: StickParams) -> float:
    """The yaw-rate setpoint, rad/s (StickYaw, without its MPC_MAN_Y_TAU filter)."""
    return expo_deadzone(s.yaw, p.yaw_expo, p.hold_deadzone) * math.radians(p.yaw_rate_max)


def tilt_acceleration(s: Sticks, p: StickParams, yaw: float, gravity: float) -> tuple[float, float]:
    """Altitude mode: the NED north/east acceleration the sticks ask for, m/s² (StickTiltXY)."""
    fwd, right = _unit_limited(_clip1(s.pitch), _clip1(s.roll))
    scale = math.tan(math.radians(p.tilt_max)) * gravity
    return _heading(fwd * scale, right * scale, yaw)


def wants_takeoff(s: Sticks) -> bool:
    """FlightTaskManualAltitude::_checkTakeoff: the throttle stick above 65 %."""
    return s.throttle > TAKEOFF_THROTTLE

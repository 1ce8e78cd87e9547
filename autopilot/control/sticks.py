"""Stick law of PX4's manual position and altitude modes: normalised sticks to velocity, climb rate, yaw rate
and tilt (docs/px4-compatibility.md §10).

As PX4's flight_mode_manager/tasks/Utility/Sticks.cpp, each stick gets a deadzone and then an expo curve
(mathlib ``expo_deadzone``, deadzone MPC_HOLD_DZ for every axis). FlightTaskManualPosition scales the pitch/roll
pair, limited to unit length, by MPC_VEL_MANUAL and turns it into the heading frame; FlightTaskManualAltitude
scales the zero-centred throttle by MPC_Z_VEL_MAX_UP / MPC_Z_VEL_MAX_DN; StickYaw scales yaw by MPC_MAN_Y_MAX;
StickTiltXY maps the raw pitch/roll pair (no expo, no deadzone) to a horizontal acceleration of
tan(MPC_MAN_TILT_MAX) g at full deflection. PX4's default position mode (MPC_POS_MODE 4,
FlightTaskManualAcceleration) runs StickAccelerationXY instead of the direct velocity mapping:
:func:`acceleration_step`. Pure functions; the one stateful law takes and returns its state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from autopilot.common.compiled import python_class
from autopilot.common.rotations import wrap_pi
from autopilot.paramspec import px4

POS_MODE_VELOCITY, POS_MODE_ACCELERATION = 0, 4  # MPC_POS_MODE values flown here
TAKEOFF_THROTTLE = 0.3  # zero-centred throttle above which the manual modes take off (65 % stick), PX4 _checkTakeoff


THR_CURVE_HOVER, THR_CURVE_LINEAR, THR_CURVE_HOVER_PARAM = 0, 1, 2  # MPC_THR_CURVE values


@python_class
@dataclass(frozen=True)
class AttitudeStickParams:
    """PX4's parameters of STABILIZED and ACRO (autopilot/control/attitude_sticks.py), with PX4 main's defaults
    (mc_att_control's MPC_MANTHR_MIN, mc_pos_control's MPC_THR_CURVE, mc_rate_control's mc_acro_params.yaml)."""

    manthr_min: float = px4(0.08, "MPC_MANTHR_MIN", 0.0, 1.0, "", "stabilized: collective at zero throttle in flight")
    thr_curve: int = px4(
        THR_CURVE_HOVER,
        "MPC_THR_CURVE",
        0,
        2,
        "",
        "stabilized throttle: 0/2 hover thrust at the centre, 1 linear",
        modelled="0 and 2 alike (the airframe's hover thrust; no hover thrust estimator)",
    )
    acro_roll_max: float = px4(100.0, "MC_ACRO_R_MAX", 0.0, 1800.0, "deg/s", "acro: roll rate at full stick")
    acro_pitch_max: float = px4(100.0, "MC_ACRO_P_MAX", 0.0, 1800.0, "deg/s", "acro: pitch rate at full stick")
    acro_yaw_max: float = px4(100.0, "MC_ACRO_Y_MAX", 0.0, 1800.0, "deg/s", "acro: yaw rate at full stick")
    acro_expo: float = px4(0.0, "MC_ACRO_EXPO", 0.0, 1.0, "", "acro: roll/pitch expo (0 linear, 1 cubic)")
    acro_expo_y: float = px4(0.0, "MC_ACRO_EXPO_Y", 0.0, 1.0, "", "acro: yaw expo (0 linear, 1 cubic)")
    acro_supexpo: float = px4(0.0, "MC_ACRO_SUPEXPO", 0.0, 0.95, "", "acro: roll/pitch super expo (0: none)")
    acro_supexpoy: float = px4(0.0, "MC_ACRO_SUPEXPOY", 0.0, 0.95, "", "acro: yaw super expo (0: none)")

    def __post_init__(self) -> None:
        if self.thr_curve not in (THR_CURVE_HOVER, THR_CURVE_LINEAR, THR_CURVE_HOVER_PARAM):
            raise ValueError("MPC_THR_CURVE must be 0, 1 or 2")


@python_class
@dataclass(frozen=True)
class StickParams:
    """PX4's parameters, with PX4 SITL's defaults (mc_pos_control's multicopter_position_mode_params)."""

    hold_deadzone: float = px4(0.1, "MPC_HOLD_DZ", 0.0, 1.0, "", "deadzone of every stick, fraction of full deflection")
    xy_expo: float = px4(0.6, "MPC_XY_MAN_EXPO", 0.0, 1.0, "", "pitch/roll stick expo")
    z_expo: float = px4(0.6, "MPC_Z_MAN_EXPO", 0.0, 1.0, "", "throttle stick expo")
    yaw_expo: float = px4(0.6, "MPC_YAW_EXPO", 0.0, 1.0, "", "yaw stick expo")
    vel_manual: float = px4(10.0, "MPC_VEL_MANUAL", 3.0, 20.0, "m/s", "position mode speed at full pitch/roll")
    z_vel_max_up: float = px4(3.0, "MPC_Z_VEL_MAX_UP", 0.5, 8.0, "m/s", "climb rate at full throttle (and offboard)")
    z_vel_max_dn: float = px4(1.5, "MPC_Z_VEL_MAX_DN", 0.5, 4.0, "m/s", "descent rate at zero throttle (and offboard)")
    yaw_rate_max: float = px4(150.0, "MPC_MAN_Y_MAX", 0.0, 400.0, "deg/s", "yaw rate at full yaw stick")
    tilt_max: float = px4(35.0, "MPC_MAN_TILT_MAX", 1.0, 90.0, "deg", "altitude mode tilt at full pitch/roll")
    hold_max_xy: float = px4(0.8, "MPC_HOLD_MAX_XY", 0.0, 3.0, "m/s", "speed below which the position locks")
    hold_max_z: float = px4(0.6, "MPC_HOLD_MAX_Z", 0.0, 3.0, "m/s", "climb rate below which the altitude locks")
    pos_mode: int = px4(
        4, "MPC_POS_MODE", 0, 4, "", "0 direct velocity, 4 acceleration based", modelled="0 and 4 (1 to 3 refused)"
    )
    acc_hor: float = px4(
        3.0, "MPC_ACC_HOR", 2.0, 15.0, "m/s²", "acceleration scale of position mode (and of the envelope)"
    )
    jerk_max: float = px4(8.0, "MPC_JERK_MAX", 0.5, 500.0, "m/s³", "position mode acceleration slew rate")
    tilt_max_air: float = px4(
        45.0, "MPC_TILTMAX_AIR", 20.0, 89.0, "deg", "position mode acceleration limit (and the envelope's tilt)"
    )
    attitude: AttitudeStickParams = field(default_factory=AttitudeStickParams)  # STABILIZED's and ACRO's

    def __post_init__(self) -> None:
        if self.pos_mode not in (POS_MODE_VELOCITY, POS_MODE_ACCELERATION):
            raise ValueError("MPC_POS_MODE must be 0 or 4 (PX4's 1 to 3 are not flown here)")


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


BRAKE_BOOST_TAU = 0.8  # s, StickAccelerationXY's brake boost filter


class AccelerationXY(NamedTuple):
    """StickAccelerationXY's state: the slew-limited stick acceleration, the integrated velocity setpoint and the
    brake boost filter, all NED."""

    accel: tuple[float, float]
    velocity: tuple[float, float]
    boost: float = 1.0


def acceleration_start(velocity: tuple[float, float]) -> AccelerationXY:
    """The state on entering position mode: the velocity setpoint starts at the vehicle's velocity."""
    return AccelerationXY((0.0, 0.0), velocity, 1.0)


def _sqrt_linear(x: float) -> float:
    """PX4 math::sqrt_linear: √x below 1, x above (more drag at low speed, so the setpoint reaches zero)."""
    return math.sqrt(x) if x < 1.0 else x


def acceleration_step(
    st: AccelerationXY, s: Sticks, p: StickParams, yaw: float, dt: float, gravity: float
) -> tuple[AccelerationXY, tuple[float, float]]:
    """One step of position mode with MPC_POS_MODE 4 (StickAccelerationXY::generateSetpoints): the sticks (expo,
    deadzone, unit length, heading frame) ask for 2 MPC_ACC_HOR, slewed at MPC_JERK_MAX; a drag of
    2 MPC_ACC_HOR / MPC_VEL_MANUAL (boosted up to max(2, √MPC_VEL_MANUAL) with centred sticks) limits the speed to
    MPC_VEL_MANUAL and brakes; the result, tilt-limited, integrates into the velocity setpoint. Returns the new
    state and the acceleration setpoint (the velocity setpoint is in the state)."""
    fwd = expo_deadzone(s.pitch, p.xy_expo, p.hold_deadzone)
    right = expo_deadzone(s.roll, p.xy_expo, p.hold_deadzone)
    sn, se = _heading(*_unit_limited(fwd, right), yaw)
    scale = 2.0 * p.acc_hor  # "because of drag the average acceleration is half"
    step = p.jerk_max * dt
    ax = st.accel[0] + max(-step, min(step, sn * scale - st.accel[0]))
    ay = st.accel[1] + max(-step, min(step, se * scale - st.accel[1]))
    centred = sn == 0.0 and se == 0.0
    boost_target = max(2.0, math.sqrt(p.vel_manual)) if centred else 1.0
    boost = st.boost + dt / (BRAKE_BOOST_TAU + dt) * (boost_target - st.boost)
    vx, vy = st.velocity
    speed = math.hypot(vx, vy)
    k = scale / p.vel_manual * boost * (_sqrt_linear(speed) / speed if speed > 0.0 else 0.0)
    dx, dy = k * vx, k * vy
    if ax * ax + ay * ay < 1e-7 and speed * speed < (dx * dx + dy * dy) * dt * dt:
        dx = dy = vx = vy = 0.0  # drag must not reverse the velocity (oscillation around zero)
    out_x, out_y = ax - dx, ay - dy
    limit = math.tan(math.radians(p.tilt_max_air)) * gravity
    norm = math.hypot(out_x, out_y)
    if norm > limit:
        out_x, out_y = out_x * limit / norm, out_y * limit / norm
    return AccelerationXY((ax, ay), (vx + out_x * dt, vy + out_y * dt), boost), (out_x, out_y)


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


MAX_YAW_LEAD = 1.0  # rad, how far the manual yaw setpoint may run ahead of the heading


def turn_yaw(setpoint: float, yawing: bool, rate: float, dt: float, yaw: float) -> tuple[float, bool]:
    """The yaw setpoint and whether the stick is turning it, one step on, at the yaw stick's ``rate`` from the
    heading ``yaw``: PX4 StickYaw, the heading locking where the turn stopped."""
    if rate != 0.0:
        # the setpoint leads the heading by at most MAX_YAW_LEAD, so a turn faster than the attitude loop
        # follows never winds the error past half a turn (which would reverse it)
        lead = wrap_pi(setpoint + rate * dt - yaw)
        return wrap_pi(yaw + max(-MAX_YAW_LEAD, min(MAX_YAW_LEAD, lead))), True
    if yawing:  # PX4 StickYaw::updateYawLock: hold the heading where the turn stopped
        return yaw, False
    return setpoint, False

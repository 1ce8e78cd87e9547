"""PX4's multicopter flight envelope as pure functions of values (docs/px4-compatibility.md §10).

The paper's position loop (autopilot/control/position.py) clips each horizontal force axis on its own and has no
speed limits. With an :class:`EnvelopeParams` the same gains become PX4's cascade: a velocity setpoint from the
position error (gain K3/K4), limited to the mode's horizontal speed with its direction kept (along a leg the
cross-track part first, PX4 FlightTaskAuto's line following), a vertical speed within the mode's climb and descent
limits, an acceleration K4 (v_sp − v) whose horizontal part is saturated inside PX4's tilt cone
(ControlMath::limitTilt, MPC_TILTMAX_AIR) and within the thrust left after the vertical part (PositionControl's
thrust priority), and the landing descent speed of FlightTaskAuto (math::gradual between MPC_LAND_ALT2 and
MPC_LAND_ALT1).

The defaults are what a PX4 multicopter SITL runs with after boot (PX4-Autopilot main, airframe 4001_gz_x500,
which sources ROMFS rc.mc_defaults): the table with each value's source file and commit is in
docs/px4-compatibility.md §10.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import Vec3
from autopilot.paramspec import px4, shared

XY_CRUISE = 5.0  # m/s, MPC_XY_CRUISE (the position loop's max_horizontal_speed in the px4 profile)
# PX4's position and velocity gains as the paper's K3 = MPC_*_P × MPC_*_VEL_P_ACC and K4 = MPC_*_VEL_P_ACC
# (mc_pos_control: MPC_XY_P 0.95, MPC_XY_VEL_P_ACC 1.8, MPC_Z_P 1.0, MPC_Z_VEL_P_ACC 4.0), without the paper's
# waypoint overshoot term Kpr (PX4 has none)
PX4_KPR: Vec3 = (0.0, 0.0, 0.0)
PX4_K3: Vec3 = (0.95 * 1.8, 0.95 * 1.8, 1.0 * 4.0)
PX4_K4: Vec3 = (1.8, 1.8, 4.0)
RTL_RETURN_ALT = 30.0  # m, RTL_RETURN_ALT (rc.mc_defaults; 60 in rtl_params; the commander's rtl_altitude)


@python_class
@dataclass(frozen=True)
class EnvelopeParams:
    """PX4 SITL values after boot (module.yaml defaults, then rc.mc_defaults)."""

    xy_vel_max: float = px4(
        12.0, "MPC_XY_VEL_MAX", 0.0, 20.0, "m/s", "maximum horizontal speed of every velocity-controlled mode"
    )
    z_vel_max_up: float = shared(3.0, "MPC_Z_VEL_MAX_UP")  # m/s, the climb rate limit offboard
    z_vel_max_dn: float = shared(1.5, "MPC_Z_VEL_MAX_DN")  # m/s, the descent rate limit offboard
    z_v_auto_up: float = px4(3.0, "MPC_Z_V_AUTO_UP", 0.5, 8.0, "m/s", "climb rate in autonomous modes")
    z_v_auto_dn: float = px4(
        1.5, "MPC_Z_V_AUTO_DN", 0.5, 4.0, "m/s", "descent rate in autonomous modes (landing above MPC_LAND_ALT1)"
    )
    acc_hor: float = shared(3.0, "MPC_ACC_HOR")  # m/s², how fast the horizontal velocity setpoint may change
    acc_up_max: float = px4(4.0, "MPC_ACC_UP_MAX", 2.0, 15.0, "m/s²", "how fast the climb-rate setpoint may grow")
    acc_down_max: float = px4(3.0, "MPC_ACC_DOWN_MAX", 2.0, 15.0, "m/s²", "how fast the descent-rate setpoint may grow")
    tilt_max_deg: float = shared(45.0, "MPC_TILTMAX_AIR")  # deg, the cone around the vertical the thrust stays in
    tko_speed: float = px4(1.5, "MPC_TKO_SPEED", 1.0, 5.0, "m/s", "take-off climb rate")
    land_alt1: float = px4(10.0, "MPC_LAND_ALT1", 0.0, 122.0, "m", "landing: MPC_Z_V_AUTO_DN above this height")
    land_alt2: float = px4(
        5.0, "MPC_LAND_ALT2", 0.0, 122.0, "m", "landing: MPC_LAND_SPEED below this height (linear in between)"
    )
    yaw_mode: int = px4(
        0, "MPC_YAW_MODE", 0, 3, "", "heading: 0 to waypoint, 1 to home, 2 away from home, 3 along trajectory"
    )
    # the default is rc.mc_defaults' (10 in navigator's module.yaml)
    acceptance_radius: float = px4(
        2.0, "NAV_ACC_RAD", 0.05, 200.0, "m", "acceptance radius of mission items without one"
    )
    # the default is rc.mc_defaults' (30 in rtl_params)
    rtl_descend_alt: float = px4(10.0, "RTL_DESCEND_ALT", 0.0, 200.0, "m", "RTL: height over home before landing")
    rtl_land_delay: float = px4(
        0.0, "RTL_LAND_DELAY", -1.0, 300.0, "s", "RTL: hover at RTL_DESCEND_ALT before landing (< 0: forever)"
    )
    disarm_preflight: float = px4(
        10.0, "COM_DISARM_PRFLT", -1.0, 20.0, "s", "armed without a take-off before disarm (≤ 0: off)"
    )
    # the velocity loop's integral gains (PositionControl::_velocityControl; see velocity_integral)
    vel_i_xy: float = px4(0.4, "MPC_XY_VEL_I_ACC", 0.0, 60.0, "1/s²", "horizontal velocity integral gain")
    vel_i_z: float = px4(2.0, "MPC_Z_VEL_I_ACC", 0.2, 3.0, "1/s²", "vertical velocity integral gain")

    def __post_init__(self) -> None:
        if not 0.0 < self.tilt_max_deg < 90.0:
            raise ValueError("MPC_TILTMAX_AIR must lie in (0, 90) degrees")
        if self.land_alt2 > self.land_alt1:
            raise ValueError("MPC_LAND_ALT2 must not exceed MPC_LAND_ALT1")


class Limits(NamedTuple):
    """The speed envelope of one step (the flight controller picks it by mode)."""

    xy: float  # m/s, horizontal speed
    up: float  # m/s, climb rate
    down: float  # m/s, descent rate
    tilt: float  # rad, tilt cone half-angle
    thrust: float  # N, collective thrust available


def gradual(x: float, x_low: float, x_high: float, y_low: float, y_high: float) -> float:
    """PX4 mathlib's math::gradual: y_low below x_low, y_high above x_high, linear in between."""
    if x <= x_low:
        return y_low
    if x >= x_high:
        return y_high
    return y_low + (x - x_low) / (x_high - x_low) * (y_high - y_low)


def landing_speed(height: float, e: EnvelopeParams, land_speed: float) -> float:
    """Descent rate of an automatic landing at ``height`` m above the ground (PX4 FlightTaskAuto's land setpoint:
    gradual(height, MPC_LAND_ALT2, MPC_LAND_ALT1, MPC_LAND_SPEED, MPC_Z_V_AUTO_DN) in
    FlightTaskAuto::_prepareLandSetpoints)."""
    return gradual(height, e.land_alt2, e.land_alt1, land_speed, e.z_v_auto_dn)


def takeoff_speed(height: float, e: EnvelopeParams) -> float:
    """Climb rate of a take-off at ``height`` m above the ground: MPC_TKO_SPEED up to MPC_LAND_ALT1, then
    MPC_Z_V_AUTO_UP (FlightTaskAuto::_prepareTakeoffSetpoints)."""
    return e.z_v_auto_up if height > e.land_alt1 else e.tko_speed


def cap(v: tuple[float, float], limit: float) -> tuple[float, float]:
    """Scale a horizontal vector down to ``limit`` keeping its direction."""
    n = math.hypot(v[0], v[1])
    if n <= limit or n == 0.0:
        return v
    return v[0] * limit / n, v[1] * limit / n


def horizontal_velocity(
    error: tuple[float, float],
    gain: float,
    limit: float,
    direction: tuple[float, float] | None = None,
    floor: float = 0.0,
) -> tuple[float, float]:
    """Velocity setpoint toward a horizontal position ``error`` (target − position) at most ``limit`` m/s.

    With a leg ``direction`` (unit vector from the leg's start to its end) the error splits into its cross-track
    part, flown first (the vehicle returns to the line), and its along-track part, given the speed that is left:
    the vehicle keeps to the line however far the end is; up to the end the along-track speed stays at least
    ``floor`` (a waypoint flown through). Without one the direction to the target is kept."""
    if direction is None:
        return cap((gain * error[0], gain * error[1]), limit)
    ux, uy = direction
    along = error[0] * ux + error[1] * uy
    cross = cap((gain * (error[0] - along * ux), gain * (error[1] - along * uy)), limit)
    left = math.sqrt(max(limit * limit - cross[0] ** 2 - cross[1] ** 2, 0.0))
    va = max(-left, min(left, gain * along))
    if along > 0.0:
        va = max(va, min(floor, left))
    return cross[0] + va * ux, cross[1] + va * uy


def leg_direction(start: Vec3 | None, end: Vec3) -> tuple[float, float] | None:
    """Unit horizontal vector of the leg ``start`` → ``end``; None without a start or for a (nearly) vertical leg."""
    if start is None:
        return None
    dx, dy = end[0] - start[0], end[1] - start[1]
    n = math.hypot(dx, dy)
    return None if n < 1e-3 else (dx / n, dy / n)


def cross_track(start: Vec3, end: Vec3, position: Vec3) -> float:
    """Horizontal distance of ``position`` from the line through ``start`` and ``end``, m."""
    d = leg_direction(start, end)
    ex, ey = position[0] - start[0], position[1] - start[1]
    if d is None:
        return math.hypot(ex, ey)
    return abs(ex * d[1] - ey * d[0])


def slew(previous: float, target: float, rate_up: float, rate_down: float, dt: float) -> float:
    """``target`` reached from ``previous`` at most ``rate_up`` dt higher or ``rate_down`` dt lower."""
    return max(previous - rate_down * dt, min(previous + rate_up * dt, target))


def slew_xy(previous: tuple[float, float], target: tuple[float, float], rate: float, dt: float) -> tuple[float, float]:
    """A horizontal setpoint moved toward ``target`` by at most ``rate`` dt (a change of direction counts); slowing
    down along its own direction is free, so the position loop brakes as hard as its gain asks (gain × speed:
    4.75 m/s² from 5 m/s at MPC_XY_P 0.95, where PX4's trajectory plans its braking at MPC_ACC_HOR)."""
    n = math.hypot(previous[0], previous[1])
    if n > 0.0:
        ux, uy = previous[0] / n, previous[1] / n
        along = target[0] * ux + target[1] * uy
        if 0.0 <= along < n:  # the braking part is taken at once, the rest within the rate
            previous = (along * ux, along * uy)
    d = cap((target[0] - previous[0], target[1] - previous[1]), rate * dt)
    return previous[0] + d[0], previous[1] + d[1]


def limit_force(fx: float, fy: float, fz: float, tilt: float, thrust_max: float) -> Vec3:
    """The force (NED, fz < 0 up) with its horizontal part scaled down, direction kept, into the tilt cone and into
    the thrust left after the vertical part (PX4 PositionControl: vertical first, ControlMath::limitTilt)."""
    up = -fz
    h = math.hypot(fx, fy)
    room = up * math.tan(tilt)
    if thrust_max < math.inf:
        room = min(room, math.sqrt(max(thrust_max * thrust_max - up * up, 0.0)))
    if h > room:
        s = room / h if h > 0.0 else 0.0
        fx, fy = fx * s, fy * s
    return fx, fy, fz


def velocity_integral(
    integral: Vec3,
    error: Vec3,
    accel_xy: tuple[float, float],
    accel_xy_limited: tuple[float, float],
    z_low: bool,
    z_high: bool,
    e: EnvelopeParams,
    gain_p_xy: float,
    gravity: float,
    dt: float,
) -> Vec3:
    """The velocity loop's integral (m/s², added to the acceleration K4 (v_sp − v)) one step on, with PX4's
    anti-windup (PositionControl::_velocityControl).

    ``error`` is v_sp − v (NED). Vertically the error is not integrated while it would push further into a
    saturated thrust: ``z_low`` (the upward force at its minimum) with a downward error, ``z_high`` (at its
    maximum) with an upward one; the vertical integral stays within ±g. Horizontally the tracking anti-windup of
    Rundqwist (1990): the error less 2 / MPC_XY_VEL_P_ACC times the acceleration the tilt cone and the thrust
    took away (``accel_xy`` asked, ``accel_xy_limited`` flown), so saturation unwinds the integral."""
    ez = error[2]
    if (z_low and ez >= 0.0) or (z_high and ez <= 0.0):
        ez = 0.0
    arw = 2.0 / gain_p_xy if gain_p_xy > 0.0 else 0.0
    ex = error[0] - arw * (accel_xy[0] - accel_xy_limited[0])
    ey = error[1] - arw * (accel_xy[1] - accel_xy_limited[1])
    iz = integral[2] + ez * e.vel_i_z * dt
    return (integral[0] + ex * e.vel_i_xy * dt, integral[1] + ey * e.vel_i_xy * dt, max(-gravity, min(gravity, iz)))

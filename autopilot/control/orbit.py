"""Orbit setpoints (PX4's POSCTL.ORBIT, MAV_CMD_DO_ORBIT), pure geometry on NED floats.

As PX4 src/modules/flight_mode_manager/tasks/Orbit/FlightTaskOrbit.cpp: the radius is clipped to
[1 m, MC_ORBIT_RAD_MAX], the speed to ±10 m/s and then lowered until v²/r < 2 m/s² (a small radius matters more
than a high speed); a positive velocity (a positive MAVLink radius) turns clockwise seen from above. Off the
circle (more than 1 m radially, or more than NAV_MC_ALT_RAD vertically) the vehicle first flies to the closest
point of the circle at the orbit's altitude, facing the centre; on it, the setpoint is the point of the circle at
the vehicle's bearing from the centre, the tangential velocity plus PX4's radial correction (r − d, 1/s) and the
centripetal acceleration as feed-forward,
and the yaw of the ORBIT_YAW_BEHAVIOUR (MC_ORBIT_YAW_MOD when the command leaves it unset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import Vec3
from autopilot.paramspec import px4

RADIUS_MIN = 1.0  # m, FlightTaskOrbit _radius_min
VELOCITY_MAX = 10.0  # m/s, FlightTaskOrbit _velocity_max
ACCELERATION_MAX = 2.0  # m/s², FlightTaskOrbit _acceleration_max (centripetal)
ON_CIRCLE_RADIAL = 1.0  # m, FlightTaskOrbit _horizontal_acceptance_radius
ON_CIRCLE_VERTICAL = 0.8  # m, PX4 NAV_MC_ALT_RAD default
DEFAULT_VELOCITY = 1.0  # m/s, FlightTaskOrbit::activate
# ORBIT_YAW_BEHAVIOUR (MAVLink), the values of MC_ORBIT_YAW_MOD
YAW_CENTER, YAW_INITIAL, YAW_UNCONTROLLED, YAW_TANGENT, YAW_RC = 0, 1, 2, 3, 4


@python_class
@dataclass(frozen=True)
class OrbitParams:
    radius_max: float = px4(1000.0, "MC_ORBIT_RAD_MAX", 1.0, 10000.0, "m", "maximum orbit radius")
    yaw_mode: int = px4(
        YAW_CENTER,
        "MC_ORBIT_YAW_MOD",
        0,
        4,
        "",
        "orbit yaw when DO_ORBIT's param3 is NaN: 0 centre, 1 initial heading, 2 uncontrolled, 3 tangent, 4 RC",
        modelled="4 (RC) holds the heading",
    )


@dataclass(frozen=True)
class Orbit:
    center: Vec3  # NED, m; its z is the altitude flown
    radius: float  # m, > 0
    velocity: float  # m/s; > 0 clockwise seen from above
    yaw_behaviour: int = YAW_CENTER
    initial_heading: float = 0.0  # rad, the heading when the orbit was commanded (YAW_INITIAL)

    @property
    def signed_radius(self) -> float:
        """ORBIT_EXECUTION_STATUS radius: negative counter-clockwise (PX4 signNoZero(v) × r)."""
        return self.radius if self.velocity >= 0 else -self.radius


class OrbitSetpoint(NamedTuple):
    position: Vec3
    velocity: Vec3
    acceleration: Vec3
    yaw: float
    on_circle: bool


def sanitize(radius: float, velocity: float, radius_max: float) -> tuple[float, float]:
    """PX4 FlightTaskOrbit::_sanitizeParams: radius into [1, radius_max], speed into ±10 m/s, then the speed
    lowered to sqrt(a_max r) when v² ≥ a_max r."""
    radius = min(max(radius, RADIUS_MIN), max(radius_max, RADIUS_MIN))
    velocity = min(max(velocity, -VELOCITY_MAX), VELOCITY_MAX)
    if velocity * velocity >= ACCELERATION_MAX * radius:
        velocity = math.copysign(math.sqrt(ACCELERATION_MAX * radius), velocity)
    return radius, velocity


def on_circle(o: Orbit, position: Vec3) -> bool:
    """PX4 FlightTaskOrbit::_is_position_on_circle."""
    d = math.hypot(position[0] - o.center[0], position[1] - o.center[1])
    return abs(d - o.radius) < ON_CIRCLE_RADIAL and abs(position[2] - o.center[2]) < ON_CIRCLE_VERTICAL


def setpoint(o: Orbit, position: Vec3, yaw: float) -> OrbitSetpoint:
    """The setpoint for this step at ``position`` (NED) with the vehicle's ``yaw`` (rad)."""
    dn, de = position[0] - o.center[0], position[1] - o.center[1]
    d = math.hypot(dn, de)
    if d > 1e-6:
        un, ue = dn / d, de / d
    else:  # at the centre: leave it straight ahead (PX4 would have no direction at all)
        un, ue = math.cos(yaw), math.sin(yaw)
    point = (o.center[0] + o.radius * un, o.center[1] + o.radius * ue, o.center[2])
    if not on_circle(o, position):
        face = math.atan2(-ue, -un) if d > 1e-6 else yaw
        return OrbitSetpoint(point, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), face, False)
    v = o.velocity
    radial = o.radius - d  # PX4 adds this radial velocity to stay on the radius (1/s gain)
    vel = (-ue * v + radial * un, un * v + radial * ue, 0.0)
    a = v * v / o.radius
    acc = (-un * a, -ue * a, 0.0)
    return OrbitSetpoint(point, vel, acc, _yaw(o, un, ue, yaw), True)


def _yaw(o: Orbit, un: float, ue: float, yaw: float) -> float:
    """PX4 FlightTaskOrbit::_generate_circle_yaw_setpoints; (un, ue) is the unit vector centre → vehicle."""
    b = o.yaw_behaviour
    if b == YAW_INITIAL or b == YAW_RC:  # no sticks here: the RC-controlled heading stays where it was
        return o.initial_heading
    if b == YAW_UNCONTROLLED:
        return yaw
    if b == YAW_TANGENT:
        s = 1.0 if o.velocity >= 0 else -1.0
        return math.atan2(s * un, -s * ue)
    return math.atan2(-ue, -un)

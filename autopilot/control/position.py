"""Position loop of IMAV-M (docs/vehicle-model.md §3), written in NED.

r̄ = w + Kpr (w − r);  F_G = m (g e3_up + K3 (r̄ − r) + K4 (v̄ − v)), clipped;  F̄ = ‖F_G‖.
In NED "up" is −e3, and the body thrust axis is −z_B, so the commanded body z axis in world components is
n = −F_G / F̄ and the attitude command is D̄ = R3(ψ̄) R2(θ̄) R1(φ̄) with φ̄ = −atan2(n2, n3), θ̄ = asin(n1); with
this sequence D̄ᵀ e3 = n whatever ψ̄.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.common.linalg3 import Mat3, Vec3, clip
from autopilot.common.rotations import dcm_from_euler123


@dataclass(frozen=True)
class PositionParams:
    Kpr: Vec3 = (0.05, 0.05, 0.0)  # waypoint overshoot gain (x, y horizontal; z unused)
    K3: Vec3 = (0.3, 0.3, 0.3)  # position gain, 1/s²
    K4: Vec3 = (1.0, 1.0, 1.0)  # velocity gain, 1/s
    horizontal_force_max: float = 5.66  # N per axis (m g tan 30°)
    vertical_force_min: float = 0.98  # N upward (0.1 m g)
    vertical_force_max: float = 19.62  # N upward (2 m g)
    max_horizontal_speed: float = math.inf  # m/s; beyond IMAV-M: caps the horizontal position error so the
    # steady-state speed K3/K4 |e| stays below it (PX4 MPC_XY_CRUISE, DO_CHANGE_SPEED)


class ThrustAttitude(NamedTuple):
    thrust: float  # F̄, N
    D_bar: Mat3  # raw attitude command
    tilt: float  # rad


def position_command(p: PositionParams, waypoint: Vec3, position: Vec3) -> Vec3:
    """r̄ = w + Kpr (w − r)."""
    k = p.Kpr
    return (
        waypoint[0] + k[0] * (waypoint[0] - position[0]),
        waypoint[1] + k[1] * (waypoint[1] - position[1]),
        waypoint[2] + k[2] * (waypoint[2] - position[2]),
    )


def thrust_attitude(
    p: PositionParams,
    mass: float,
    gravity: float,
    r_bar: Vec3,
    v_bar: Vec3,
    position: Vec3,
    velocity: Vec3,
    yaw_bar: float,
    accel_ff: Vec3 = (0.0, 0.0, 0.0),
) -> ThrustAttitude:
    k3, k4, h = p.K3, p.K4, p.horizontal_force_max
    ex, ey = r_bar[0] - position[0], r_bar[1] - position[1]
    if p.max_horizontal_speed < math.inf and k3[0] > 0:
        limit = p.max_horizontal_speed * k4[0] / k3[0]
        dist = math.hypot(ex, ey)
        if dist > limit:
            ex, ey = ex * limit / dist, ey * limit / dist
    fx = clip(mass * (k3[0] * ex + k4[0] * (v_bar[0] - velocity[0]) + accel_ff[0]), -h, h)
    fy = clip(mass * (k3[1] * ey + k4[1] * (v_bar[1] - velocity[1]) + accel_ff[1]), -h, h)
    fz = mass * (k3[2] * (r_bar[2] - position[2]) + k4[2] * (v_bar[2] - velocity[2]) + accel_ff[2] - gravity)
    fz = clip(fz, -p.vertical_force_max, -p.vertical_force_min)  # upward force between the two limits
    thrust = math.sqrt(fx * fx + fy * fy + fz * fz)
    n1, n2, n3 = -fx / thrust, -fy / thrust, -fz / thrust
    phi = -math.atan2(n2, n3)
    theta = math.asin(max(-1.0, min(1.0, n1)))
    return ThrustAttitude(thrust, dcm_from_euler123(phi, theta, yaw_bar), math.acos(n3))

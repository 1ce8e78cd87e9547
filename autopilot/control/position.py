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

from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import Mat3, Vec3, clip
from autopilot.common.rotations import dcm_from_euler123
from autopilot.control import envelope
from autopilot.paramspec import XY_Z, own, px4, unlimited_at


@python_class
@dataclass(frozen=True)
class PositionParams:
    Kpr: Vec3 = (0.05, 0.05, 0.0)  # waypoint overshoot gain (x, y horizontal; z unused)
    K3: Vec3 = own((0.3, 0.3, 0.3), "POS_K3", 0.0, 50.0, "1/s²", "position gain K3", axes=XY_Z)
    K4: Vec3 = own((1.0, 1.0, 1.0), "POS_K4", 0.0, 50.0, "1/s", "velocity gain K4", axes=XY_Z)
    horizontal_force_max: float = 5.66  # N per axis (m g tan 30°)
    vertical_force_min: float = 0.98  # N upward (0.1 m g)
    vertical_force_max: float = 19.62  # N upward (2 m g)
    # Beyond IMAV-M: caps the horizontal position error so that the steady-state speed K3/K4 |e| stays below it
    # (PX4 MPC_XY_CRUISE, DO_CHANGE_SPEED)
    max_horizontal_speed: float = px4(
        math.inf, "MPC_XY_CRUISE", 0.1, 1e6, "m/s", "horizontal speed limit (1e6 = none)", conv=unlimited_at(1e6)
    )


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


class EnvelopeOutput(NamedTuple):
    command: ThrustAttitude
    velocity_setpoint: Vec3  # NED m/s, after the speed limits and the acceleration slew (the next step's start)
    integral: Vec3 = (0.0, 0.0, 0.0)  # NED m/s², the velocity loop's integral for the next step


def thrust_attitude_envelope(
    p: PositionParams,
    e: envelope.EnvelopeParams,
    limits: envelope.Limits,
    mass: float,
    gravity: float,
    r_bar: Vec3,
    v_ff: Vec3,
    position: Vec3,
    velocity: Vec3,
    yaw_bar: float,
    previous_v_sp: Vec3,
    dt: float,
    leg_start: Vec3 | None = None,
    integral: Vec3 | None = None,
    through: float = 0.0,
) -> EnvelopeOutput:
    """The paper's gains as PX4's cascade inside PX4's envelope (autopilot/control/envelope.py).

    v_sp = (K3/K4) (r̄ − r) + v_ff: horizontally capped at ``limits.xy`` with its direction kept (along the leg
    from ``leg_start`` when given, at least ``through`` × the limit up to r̄), vertically within [−up, down];
    moved from ``previous_v_sp`` at most MPC_ACC_HOR / MPC_ACC_UP_MAX / MPC_ACC_DOWN_MAX per second.
    F_G = m (K4 (v_sp − v) − g e3), the vertical part clipped as the paper's, the horizontal part saturated in the
    tilt cone. Without limits (infinite speeds and rates, a flat cone) it is the paper's law with one cone instead of
    two axis clips. With an ``integral`` (PX4's velocity integrator, MPC_*_VEL_I_ACC) it is added to the
    acceleration and the output carries it one step on (:func:`envelope.velocity_integral`, with PX4's
    anti-windup)."""
    k3, k4 = p.K3, p.K4
    kxy = k3[0] / k4[0] if k4[0] > 0 else 0.0
    kz = k3[2] / k4[2] if k4[2] > 0 else 0.0
    err = (r_bar[0] - position[0], r_bar[1] - position[1])
    direction = envelope.leg_direction(leg_start, r_bar)
    vx, vy = envelope.horizontal_velocity(err, kxy, limits.xy, direction, through * limits.xy)
    vx, vy = envelope.cap((vx + v_ff[0], vy + v_ff[1]), limits.xy)
    vz = clip(kz * (r_bar[2] - position[2]) + v_ff[2], -limits.up, limits.down)
    target = (vx, vy, vz)
    vx, vy = envelope.slew_xy((previous_v_sp[0], previous_v_sp[1]), (vx, vy), e.acc_hor, dt)
    # NED: a growing climb rate is a falling vz, limited by MPC_ACC_UP_MAX; a growing descent by MPC_ACC_DOWN_MAX
    vz = envelope.slew(previous_v_sp[2], vz, e.acc_down_max, e.acc_up_max, dt)
    if integral is not None:
        held = ((vx, vy) != target[:2], vz != target[2])  # the slews held the setpoint back (horizontal, vertical)
        return _with_integral(p, e, limits, mass, gravity, (vx, vy, vz), held, velocity, yaw_bar, integral, dt)
    fx = mass * k4[0] * (vx - velocity[0])
    fy = mass * k4[1] * (vy - velocity[1])
    fz = mass * (k4[2] * (vz - velocity[2]) - gravity)
    fz = clip(fz, -p.vertical_force_max, -p.vertical_force_min)
    fx, fy, fz = envelope.limit_force(fx, fy, fz, limits.tilt, limits.thrust)
    return EnvelopeOutput(_command(fx, fy, fz, yaw_bar), (vx, vy, vz))


def _command(fx: float, fy: float, fz: float, yaw_bar: float) -> ThrustAttitude:
    """The thrust and attitude that produce the force (NED, fz < 0 up)."""
    thrust = math.sqrt(fx * fx + fy * fy + fz * fz)
    n1, n2, n3 = -fx / thrust, -fy / thrust, -fz / thrust
    phi = -math.atan2(n2, n3)
    theta = math.asin(max(-1.0, min(1.0, n1)))
    return ThrustAttitude(thrust, dcm_from_euler123(phi, theta, yaw_bar), math.acos(max(-1.0, min(1.0, n3))))


def _with_integral(
    p: PositionParams,
    e: envelope.EnvelopeParams,
    limits: envelope.Limits,
    mass: float,
    gravity: float,
    v_sp: Vec3,
    held: tuple[bool, bool],
    velocity: Vec3,
    yaw_bar: float,
    integral: Vec3,
    dt: float,
) -> EnvelopeOutput:
    """The velocity loop as PX4's PI: a = K4 (v_sp − v) + ∫, the force limited as without the integral, the
    integral stepped with the anti-windup of the limits it met, and kept (horizontally, vertically) while the slew
    ``held`` the setpoint back. PX4's trajectory feeds its acceleration forward, so its integral sees only
    disturbances; this setpoint ramps without a feed-forward, and a PI loop integrating the lag of every ramp
    overshoots its speed limit by the wound-up integral (MPC_XY_CRUISE by 0.7 m/s after a 0 to 5 m/s ramp)."""
    k4 = p.K4
    err = (v_sp[0] - velocity[0], v_sp[1] - velocity[1], v_sp[2] - velocity[2])
    ax, ay = k4[0] * err[0] + integral[0], k4[1] * err[1] + integral[1]
    fz_asked = mass * (k4[2] * err[2] + integral[2] - gravity)
    fz = clip(fz_asked, -p.vertical_force_max, -p.vertical_force_min)
    fx, fy, fz = envelope.limit_force(mass * ax, mass * ay, fz, limits.tilt, limits.thrust)
    z_low, z_high = fz_asked >= -p.vertical_force_min, fz_asked <= -p.vertical_force_max
    nxt = envelope.velocity_integral(
        integral, err, (ax, ay), (fx / mass, fy / mass), z_low, z_high, e, k4[0], gravity, dt
    )
    if held[0]:
        nxt = (integral[0], integral[1], nxt[2])
    if held[1]:
        nxt = (nxt[0], nxt[1], integral[2])
    return EnvelopeOutput(_command(fx, fy, fz, yaw_bar), v_sp, nxt)

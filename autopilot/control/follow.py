"""Follow-target setpoints (PX4's AUTO.FOLLOW_TARGET), pure computation on NED floats and controller time.

After PX4 src/modules/flight_mode_manager/tasks/AutoFollowTarget/ (FlightTaskAutoFollowTarget.cpp and
follow_target_estimator/TargetEstimator.cpp), simplified where noted in docs/px4-compatibility.md §7:

- the target estimate: each FOLLOW_TARGET position is blended with the prediction by the gain 1 − FLW_TGT_RS
  (lower responsiveness values follow the measurements more closely, as PX4's parameter says); the velocity is
  the message's own when it carries one, else the change of the blended position over at least
  MIN_VELOCITY_DT (two messages closer in time keep the velocity); a message that repeats the last one exactly
  (MAVSDK re-sends its last target location every second when no new one was set) is no new measurement; between
  messages the estimate is extrapolated with its velocity;
- the vehicle stands FLW_TGT_DST from the target at the follow angle FLW_TGT_FA measured clockwise from the
  target's course (180: behind it); the course is frozen while the target moves slower than 1 m/s, and the angle
  around the target turns no faster than FLW_TGT_MAX_VEL / FLW_TGT_DST;
- altitude (FLW_TGT_ALT_M): 0 and 1 (2D, and 2D over terrain: the ground here is flat) at least FLW_TGT_HT above
  home, 2 (3D) FLW_TGT_HT above the target; more than 3 m from that altitude the vehicle only climbs or sinks;
- the yaw faces the target when it is more than 1 m away; the target velocity is the velocity feed-forward;
- the sticks adjust the height (throttle, 1.5 m/s), the distance (pitch, 2 m/s) and the follow angle (roll,
  1.5 rad/s, clockwise, at most FLW_TGT_MAX_VEL / distance), each only while the vehicle is within half a second
  of that adjustment speed from its setpoint, so the setting never runs away from the vehicle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import Vec3
from autopilot.common.rotations import wrap_pi
from autopilot.paramspec import WRAP_180, px4

TARGET_TIMEOUT = 3.0  # s without FOLLOW_TARGET before the target is lost (TargetEstimator GPS_MESSAGE_STALE_TIMEOUT_MS)
ALT_ACCEPTANCE = 3.0  # m, FlightTaskAutoFollowTarget ALT_ACCEPTANCE_THRESHOLD
MIN_YAW_DISTANCE = 1.0  # m, MINIMUM_DISTANCE_TO_TARGET_FOR_YAW_CONTROL
COURSE_DEADZONE = 1.0  # m/s, TARGET_VELOCITY_DEADZONE_FOR_ORIENTATION_TRACKING
ALT_2D, ALT_2D_TERRAIN, ALT_3D = 0, 1, 2  # FLW_TGT_ALT_M
MIN_VELOCITY_DT = 0.1  # s: the shortest interval a velocity is estimated over (late messages arrive bunched)
# FlightTaskAutoFollowTarget's stick adjustment: full deflection changes the height and the distance at these
# speeds (m/s) and the angle at this rate (rad/s); applied only while the setpoint is within ADJUST_WINDOW s of
# that speed from the vehicle; the adjusted height and distance stay within [ADJUST_MIN, ADJUST_MAX] m
HEIGHT_ADJUST_SPEED, DISTANCE_ADJUST_SPEED, ANGLE_ADJUST_SPEED = 1.5, 2.0, 1.5
ADJUST_WINDOW = 0.5
ADJUST_MIN, ADJUST_MAX = 1.0, 100.0


@python_class
@dataclass(frozen=True)
class FollowParams:
    height: float = px4(8.0, "FLW_TGT_HT", 8.0, 1e4, "m", "follow height above home (3D: the target)")
    distance: float = px4(8.0, "FLW_TGT_DST", 1.0, 1e4, "m", "follow distance to the target")
    angle: float = px4(
        180.0,
        "FLW_TGT_FA",
        -1e4,
        1e4,
        "deg",
        "follow angle from the target's course, clockwise (outside ±180: wrapped)",
        conv=WRAP_180,
    )
    responsiveness: float = px4(
        0.1, "FLW_TGT_RS", 0.0, 1.0, "", "target estimator responsiveness (lower follows faster)"
    )
    altitude_mode: int = px4(
        ALT_2D,
        "FLW_TGT_ALT_M",
        0,
        2,
        "",
        "follow altitude: 0 2D, 1 2D + terrain, 2 3D",
        modelled="1 flies as 0 (flat ground)",
    )
    max_velocity: float = px4(5.0, "FLW_TGT_MAX_VEL", 0.0, 20.0, "m/s", "max tangential speed around the target")


class TargetEstimate(NamedTuple):
    position: Vec3  # NED, m, at time t
    velocity: Vec3  # NED, m/s
    t: float  # controller time of the last measurement, s
    measured: tuple[Vec3, Vec3 | None] | None = None  # the last message's own position and velocity

    def at(self, t: float) -> Vec3:
        dt = max(t - self.t, 0.0)
        p, v = self.position, self.velocity
        return (p[0] + v[0] * dt, p[1] + v[1] * dt, p[2] + v[2] * dt)


def fuse(
    est: TargetEstimate | None, position: Vec3, velocity: Vec3 | None, t: float, responsiveness: float
) -> TargetEstimate:
    """The estimate after one FOLLOW_TARGET measurement at controller time ``t``."""
    raw = (position, velocity)
    if est is None:
        return TargetEstimate(position, velocity if velocity is not None else (0.0, 0.0, 0.0), t, raw)
    if est.measured == raw:
        return est
    g = 1.0 - min(max(responsiveness, 0.0), 1.0)
    pred = est.at(t)
    pos = (
        pred[0] + g * (position[0] - pred[0]),
        pred[1] + g * (position[1] - pred[1]),
        pred[2] + g * (position[2] - pred[2]),
    )
    if velocity is None:
        dt = t - est.t
        if dt < MIN_VELOCITY_DT:
            return TargetEstimate(pos, est.velocity, t, raw)
        velocity = tuple((pos[i] - est.position[i]) / dt for i in range(3))  # type: ignore[assignment]
    assert velocity is not None
    return TargetEstimate(pos, (velocity[0], velocity[1], velocity[2]), t, raw)


class Tuning(NamedTuple):
    """The sticks' changes to FLW_TGT_HT, FLW_TGT_DST and FLW_TGT_FA while following."""

    height: float = 0.0  # m
    distance: float = 0.0  # m
    angle: float = 0.0  # rad, clockwise


def tuned(p: FollowParams, t: Tuning) -> FollowParams:
    """The follow parameters with the sticks' changes."""
    return replace(
        p,
        height=min(max(p.height + t.height, ADJUST_MIN), ADJUST_MAX),
        distance=min(max(p.distance + t.distance, ADJUST_MIN), ADJUST_MAX),
        angle=math.degrees(wrap_pi(math.radians(p.angle) + t.angle)),
    )


def adjust(
    t: Tuning,
    p: FollowParams,
    throttle: float,
    pitch: float,
    roll: float,
    dt: float,
    z_error: float,
    distance_error: float,
    angle_error: float,
) -> Tuning:
    """One step of the stick adjustment: ``p`` is the tuned setting, the sticks are shaped (deadzone, expo) in
    [-1, 1], the errors are setpoint − vehicle (NED z, distance to the target, orbit angle)."""
    height, distance, angle = t
    if abs(z_error) < HEIGHT_ADJUST_SPEED * ADJUST_WINDOW:
        height += HEIGHT_ADJUST_SPEED * throttle * dt
    if abs(distance_error) < DISTANCE_ADJUST_SPEED * ADJUST_WINDOW:
        distance += DISTANCE_ADJUST_SPEED * pitch * dt
    if abs(wrap_pi(angle_error)) < ANGLE_ADJUST_SPEED * ADJUST_WINDOW:
        angle = wrap_pi(angle + min(ANGLE_ADJUST_SPEED, p.max_velocity / max(p.distance, 1e-3)) * roll * dt)
    return Tuning(height, distance, angle)


class FollowState(NamedTuple):
    orbit_angle: float  # rad, bearing target → vehicle flown now
    course: float  # rad, the target's course last seen above the dead zone


class FollowSetpoint(NamedTuple):
    position: Vec3
    velocity: Vec3
    yaw: float
    state: FollowState


def start(est: TargetEstimate, t: float, position: Vec3, p: FollowParams) -> FollowState:
    """The follow state when the mode starts: the orbit angle where the vehicle is, the course from the target's
    motion (or, standing still, the one that puts the vehicle at the follow angle from where it is)."""
    tgt = est.at(t)
    bearing = math.atan2(position[1] - tgt[1], position[0] - tgt[0])
    v = est.velocity
    course = math.atan2(v[1], v[0]) if math.hypot(v[0], v[1]) >= COURSE_DEADZONE else bearing - math.radians(p.angle)
    return FollowState(bearing, wrap_pi(course))


def setpoint(
    p: FollowParams,
    est: TargetEstimate,
    t: float,
    dt: float,
    position: Vec3,
    yaw: float,
    entry_z: float,
    home_z: float,
    s: FollowState,
) -> FollowSetpoint:
    """The follow setpoint for this step; ``entry_z`` is the NED z when the mode started, ``home_z`` home's."""
    tgt = est.at(t)
    v = est.velocity
    course = math.atan2(v[1], v[0]) if math.hypot(v[0], v[1]) >= COURSE_DEADZONE else s.course
    wanted = wrap_pi(course + math.radians(p.angle))
    err = wrap_pi(wanted - s.orbit_angle)
    step = p.max_velocity / max(p.distance, 1e-3) * max(dt, 0.0)
    angle = wanted if abs(err) <= step else wrap_pi(s.orbit_angle + math.copysign(step, err))
    if p.altitude_mode == ALT_3D:
        z = tgt[2] - p.height
    else:
        z = min(entry_z, home_z - p.height)
    desired = (tgt[0] + p.distance * math.cos(angle), tgt[1] + p.distance * math.sin(angle), z)
    dn, de = tgt[0] - position[0], tgt[1] - position[1]
    if math.hypot(dn, de) > MIN_YAW_DISTANCE:
        yaw = math.atan2(de, dn)
    state = FollowState(angle, course)
    if abs(z - position[2]) < ALT_ACCEPTANCE:
        return FollowSetpoint(desired, (v[0], v[1], 0.0 if p.altitude_mode != ALT_3D else v[2]), yaw, state)
    return FollowSetpoint((position[0], position[1], z), (0.0, 0.0, 0.0), yaw, state)

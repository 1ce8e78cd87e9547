"""Stick laws of PX4's attitude-level manual modes: STABILIZED (and MANUAL, which a PX4 multicopter flies as
stabilized) and ACRO (docs/px4-compatibility.md §10.5). Pure functions of the sticks and the parameters.

STABILIZED (mc_att_control ``generate_attitude_setpoint``): the tilt is *linear* in the stick, unlike ALTCTL's
acceleration law. The roll/pitch pair times MPC_MAN_TILT_MAX is a rotation vector (roll · tilt, −pitch · tilt, 0)
in the heading frame, limited to MPC_MAN_TILT_MAX in length, so a forward stick tilts the nose down; the attitude
setpoint is that tilt turned by the yaw setpoint (q_yaw ⊗ q_tilt). The yaw stick (expo and deadzone, MPC_MAN_Y_MAX)
turns the yaw setpoint, which locks where the stick is released (sticks.yaw_rate). The throttle stick maps to a
normalised collective thrust through ``throttle_curve`` (MPC_THR_CURVE): through MPC_MANTHR_MIN at zero stick (0
while landed), the hover thrust at the centre and MPC_THR_MAX at full stick.

ACRO (mc_rate_control): the body rates are PX4's superexpo of each stick (MC_ACRO_EXPO / MC_ACRO_SUPEXPO for roll
and pitch, MC_ACRO_EXPO_Y / MC_ACRO_SUPEXPOY for yaw) times MC_ACRO_R_MAX / P_MAX / Y_MAX, pitch negated (a
forward stick pitches the nose down); the throttle passes straight to the collective, (throttle + 1) / 2.
"""

from __future__ import annotations

import math

from autopilot.common.linalg3 import Vec3
from autopilot.common.rotations import Quat, quat_from_rotvec, quat_mul
from autopilot.control.sticks import (
    THR_CURVE_LINEAR,
    AttitudeStickParams,
    Sticks,
    expo,
)

THR_MAX = 1.0  # PX4 MPC_THR_MAX's default: the collective at full throttle stick
THROTTLE_LOW = -0.8  # PX4 Commander: the throttle stick counts as low below this (arming in STABILIZED/ACRO)
THROTTLE_ABOVE_CENTRE = 0.2  # and as above the centre beyond this (arming in ALTCTL/POSCTL)
SUPEXPO_MAX = 0.99  # PX4 math::superexpo clips its shape parameter to [0, 0.99]


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


def superexpo(x: float, e: float, g: float) -> float:
    """PX4 math::superexpo: expo(x, e) (1 − g) / (1 − |x| g), x clipped to [−1, 1] and g to [0, 0.99]."""
    x = _clip(x, -1.0, 1.0)
    g = _clip(g, 0.0, SUPEXPO_MAX)
    return expo(x, e) * (1.0 - g) / (1.0 - abs(x) * g)


def tilt_vector(s: Sticks, tilt_max_deg: float) -> tuple[float, float]:
    """STABILIZED: the tilt as a horizontal rotation vector in the heading frame, rad: (roll, −pitch) ×
    MPC_MAN_TILT_MAX, scaled back to MPC_MAN_TILT_MAX if the pair is longer (the stick's corner)."""
    tilt = math.radians(tilt_max_deg)
    vx, vy = _clip(s.roll, -1.0, 1.0) * tilt, -_clip(s.pitch, -1.0, 1.0) * tilt
    n = math.hypot(vx, vy)
    if n > tilt:
        vx, vy = vx * tilt / n, vy * tilt / n
    return vx, vy


def stabilized_attitude(s: Sticks, tilt_max_deg: float, yaw: float) -> Quat:
    """STABILIZED: the attitude setpoint, body-to-world: the stick tilt turned to the yaw setpoint ``yaw``."""
    vx, vy = tilt_vector(s, tilt_max_deg)
    q_yaw = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))
    return quat_mul(q_yaw, quat_from_rotvec((vx, vy, 0.0)))


def throttle_curve(throttle: float, p: AttitudeStickParams, hover: float, landed: bool) -> float:
    """STABILIZED: the normalised collective thrust (1 = all rotors at full thrust) for the zero-centred throttle
    stick: linear from the minimum to MPC_THR_MAX (MPC_THR_CURVE 1), or through the ``hover`` thrust at the
    centre (0 and 2). The minimum is MPC_MANTHR_MIN in flight and 0 while ``landed``."""
    t = _clip(throttle, -1.0, 1.0)
    lo = 0.0 if landed else p.manthr_min
    if p.thr_curve == THR_CURVE_LINEAR:
        thrust = lo + (t + 1.0) * 0.5 * (THR_MAX - lo)
    elif t < 0.0:
        thrust = hover + t * (hover - lo)
    else:
        thrust = hover + t * (THR_MAX - hover)
    return min(thrust, THR_MAX)


def acro_rates(s: Sticks, p: AttitudeStickParams) -> Vec3:
    """ACRO: the body-rate setpoint (FRD), rad/s."""
    return (
        superexpo(s.roll, p.acro_expo, p.acro_supexpo) * math.radians(p.acro_roll_max),
        superexpo(-s.pitch, p.acro_expo, p.acro_supexpo) * math.radians(p.acro_pitch_max),
        superexpo(s.yaw, p.acro_expo_y, p.acro_supexpoy) * math.radians(p.acro_yaw_max),
    )


def acro_thrust(s: Sticks) -> float:
    """ACRO: the normalised collective, the throttle stick passed straight through, (throttle + 1) / 2."""
    return (_clip(s.throttle, -1.0, 1.0) + 1.0) * 0.5


def throttle_low(s: Sticks) -> bool:
    """PX4 Commander's ``_is_throttle_low``: arming in a mode without climb-rate control needs it."""
    return s.throttle < THROTTLE_LOW


def throttle_above_centre(s: Sticks) -> bool:
    """PX4 Commander's ``_is_throttle_above_center``: arming in a climb-rate-controlled manual mode refuses it."""
    return s.throttle > THROTTLE_ABOVE_CENTRE

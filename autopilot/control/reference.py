"""Attitude reference model: turns a raw attitude command into a smooth, self-consistent D̄, Ω̄ and dΩ̄/dt.

Why it exists: with the paper's K0 = 0.1 the switching term can only move s at 0.1 per second, so any jump of s
costs seconds (docs/vehicle-model.md §6). s jumps whenever D̄ steps or when Ω̄ / dΩ̄/dt disagree with D̄. This model
integrates a reference attitude whose angular acceleration is continuous (jerk is finite) and reports its exact
rate and acceleration, so the ASMC's feed-forward terms (f2 contains dΩ̄/dt) match the attitude it is asked to
track. One instance feeds the ASMC and the PD baseline alike (docs/conventions.md, Controller).

Dynamics, with e the rotation vector from the reference to the command expressed in the reference frame:

    ω_d = sat_ω(k_e e + ω_ff),   α_d = sat_α(k_ω (ω_d − ω_r)),   dα_r/dt = j = k_α (α_d − α_r)

For small signals this is a linear third-order filter per axis; gains k_α = 3p, k_ω = p, k_e = p/3 place a triple
pole at −p (``bandwidth``). The saturations bound rate and acceleration for large commands; acceleration stays
continuous because the jerk is bounded. Over a step of length h the jerk is held, so α_r, ω_r are integrated
exactly and the attitude by the rotation vector ∫ω dt.

Near a 180° error the shorter turn is ambiguous; the error quaternion's sign is chosen continuous with the previous
step while the error is large, so the turn direction, once chosen, does not flip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.rotations import Quat, quat_normalize


@python_class
@dataclass(frozen=True)
class ReferenceParams:
    bandwidth: float = 10.0  # rad/s, triple pole of the small-signal filter
    rate_max: Vec3 = (4.0, 4.0, 2.0)  # rad/s, per body axis
    accel_max: Vec3 = (40.0, 40.0, 6.0)  # rad/s², per body axis (yaw authority of the X frame is small)

    def __post_init__(self) -> None:
        if not self.bandwidth > 0 or min(self.rate_max) <= 0 or min(self.accel_max) <= 0:
            raise ValueError("reference model bandwidth and limits must be positive")


class ReferenceState(NamedTuple):
    q: Quat  # reference attitude (body-to-world quaternion): D̄ = dcm_from_quat(q)
    rate: Vec3  # Ω̄, rad/s, in the reference frame
    accel: Vec3  # dΩ̄/dt, rad/s²
    error_quat: Quat | None = None  # last error quaternion, for a continuous sign near 180°


def restart(q: Quat, rate: Vec3 = ZERO3) -> ReferenceState:
    """Start the reference at the vehicle's current attitude and body rate (on arming and on mode switches)."""
    return ReferenceState(q, rate, ZERO3, None)


def _sat(x: float, limit: float) -> float:
    return limit if x > limit else (-limit if x < -limit else x)


def error_rotvec(q_ref: Quat, q_cmd: Quat, previous: Quat | None) -> tuple[Vec3, Quat]:
    """Rotation vector from the reference to the command, in the reference frame, and the error quaternion used.

    The shorter rotation is used, except while the error is large (|w| < 0.5, beyond 120°), where the sign that
    continues the previous error quaternion wins so the turn direction stays fixed.
    """
    # q_ref* ⊗ q_cmd (quat_conj then quat_mul, written out)
    pw, px, py, pz = q_ref[0], -q_ref[1], -q_ref[2], -q_ref[3]
    qw, qx, qy, qz = q_cmd
    e = (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )
    w = e[0]
    if previous is not None and abs(w) < 0.5:
        if w * previous[0] + e[1] * previous[1] + e[2] * previous[2] + e[3] * previous[3] < 0.0:
            e = (-e[0], -e[1], -e[2], -e[3])
    elif w < 0.0:
        e = (-e[0], -e[1], -e[2], -e[3])
    w, x, y, z = e
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z), e
    k = 2.0 * math.atan2(s, w) / s  # angle may exceed π when the continued sign has w < 0
    return (k * x, k * y, k * z), e


def step(p: ReferenceParams, st: ReferenceState, q_cmd: Quat, dt: float, rate_ff: Vec3 = ZERO3) -> ReferenceState:
    """Advance the reference by dt towards the command ``q_cmd`` (with optional body-rate feed-forward)."""
    e, eq = error_rotvec(st.q, q_cmd, st.error_quat)
    ke, kw, ka = p.bandwidth / 3.0, p.bandwidth, 3.0 * p.bandwidth
    w0, a0 = st.rate, st.accel
    rm, am = p.rate_max, p.accel_max
    jerk = (
        ka * (_sat(kw * (_sat(ke * e[0] + rate_ff[0], rm[0]) - w0[0]), am[0]) - a0[0]),
        ka * (_sat(kw * (_sat(ke * e[1] + rate_ff[1], rm[1]) - w0[1]), am[1]) - a0[1]),
        ka * (_sat(kw * (_sat(ke * e[2] + rate_ff[2], rm[2]) - w0[2]), am[2]) - a0[2]),
    )
    h, h2, h3 = dt, 0.5 * dt * dt, dt * dt * dt / 6.0
    accel = (a0[0] + jerk[0] * h, a0[1] + jerk[1] * h, a0[2] + jerk[2] * h)
    rate = (
        w0[0] + a0[0] * h + jerk[0] * h2,
        w0[1] + a0[1] * h + jerk[1] * h2,
        w0[2] + a0[2] * h + jerk[2] * h2,
    )
    turn = (
        w0[0] * h + a0[0] * h2 + jerk[0] * h3,
        w0[1] * h + a0[1] * h2 + jerk[1] * h3,
        w0[2] * h + a0[2] * h2 + jerk[2] * h3,
    )
    # st.q ⊗ exp(turn) (quat_from_rotvec then quat_mul, written out)
    r0, r1, r2 = turn
    angle = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    half = 0.5 * angle
    k = math.sin(half) / angle if angle > 1e-8 else 0.5 - angle * angle / 48.0
    qw, qx, qy, qz = math.cos(half), k * r0, k * r1, k * r2
    pw, px, py, pz = st.q
    q = quat_normalize(
        (
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        )
    )
    return ReferenceState(q, rate, accel, eq)

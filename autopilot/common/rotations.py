"""Attitude representations: the one module that converts between them (docs/conventions.md, Frames and attitude).

Conventions, fixed project-wide:
- World frame NED, body frame FRD.
- The attitude matrix ``D`` maps world components to body components (v_B = D v_G), so Ḋ = −[Ω×] D (paper eq. 1).
- Quaternions are scalar-first ``(w, x, y, z)`` as on MAVLink. A quaternion ``q`` is the body-to-world rotation
  (v_G = q ⊗ v_B ⊗ q*, Hamilton product), which is what MAVLink's "rotation from NED to body" quaternion means in
  PX4; hence ``D = R(q)ᵀ`` and q̇ = ½ q ⊗ (0, Ω).
- Euler angles on MAVLink (ATTITUDE) are ZYX yaw-pitch-roll. The guidance law builds commands with the paper's
  1-2-3 sequence of passive elementary rotations, D = R3(ψ) R2(θ) R1(φ).
"""

from __future__ import annotations

import math

from autopilot.common.linalg3 import Mat3, Vec3

Quat = tuple[float, float, float, float]

QUAT_IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)


def skew(v: Vec3) -> Mat3:
    """[v×], the matrix with [v×] u = v × u."""
    return (0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)


def quat_mul(p: Quat, q: Quat) -> Quat:
    """Hamilton product p ⊗ q."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )


def quat_conj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


def quat_normalize(q: Quat) -> Quat:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not n > 0.0 or not math.isfinite(n):
        raise ValueError(f"cannot normalise quaternion {q}")
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def quat_from_rotvec(r: Vec3) -> Quat:
    """exp of a rotation vector (axis × angle) as a unit quaternion."""
    angle = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    half = 0.5 * angle
    # sin(half)/angle, with its series near zero so tiny increments keep full precision.
    k = math.sin(half) / angle if angle > 1e-8 else 0.5 - angle * angle / 48.0
    return (math.cos(half), k * r[0], k * r[1], k * r[2])


def rotvec_from_quat(q: Quat) -> Vec3:
    """log of a unit quaternion: the rotation vector of the shorter of the two equivalent rotations."""
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    k = 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)


def dcm_from_quat(q: Quat) -> Mat3:
    """Attitude matrix D (world → body components) of a body-to-world quaternion: D = R(q)ᵀ."""
    w, x, y, z = q
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (
        1.0 - 2.0 * (yy + zz), 2.0 * (xy + wz), 2.0 * (xz - wy),
        2.0 * (xy - wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz + wx),
        2.0 * (xz + wy), 2.0 * (yz - wx), 1.0 - 2.0 * (xx + yy),
    )  # fmt: skip


def quat_from_dcm(d: Mat3) -> Quat:
    """Inverse of :func:`dcm_from_quat` (Shepperd's method: no singularity, w ≥ 0)."""
    # R = Dᵀ is the usual body-to-world rotation matrix; read its elements transposed.
    r00, r01, r02 = d[0], d[3], d[6]
    r10, r11, r12 = d[1], d[4], d[7]
    r20, r21, r22 = d[2], d[5], d[8]
    tr = r00 + r11 + r22
    if tr >= r00 and tr >= r11 and tr >= r22:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r00 - r11 - r22, 0.0))
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r00 - r22, 0.0))
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 + r22 - r00 - r11, 0.0))
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    if q[0] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return quat_normalize(q)


def gibbs_from_dcm(d: Mat3, min_denominator: float = 0.0) -> Vec3:
    """Gibbs vector g = ε tan(ϑ/2) of an attitude matrix, paper eq. (11).

    ``1 + tr D`` vanishes at ϑ = π, where the Gibbs vector is infinite (paper eq. 9). ``min_denominator`` > 0
    keeps the result finite there (its sign kept), for callers that must never produce inf.
    """
    den = 1.0 + d[0] + d[4] + d[8]
    if den < min_denominator:
        den = min_denominator
    return ((d[5] - d[7]) / den, (d[6] - d[2]) / den, (d[1] - d[3]) / den)


def dcm_from_gibbs(g: Vec3) -> Mat3:
    """Attitude matrix of a Gibbs vector, paper eq. (10)."""
    g1, g2, g3 = g
    gg = g1 * g1 + g2 * g2 + g3 * g3
    k = 1.0 / (1.0 + gg)
    a = 1.0 - gg
    return (
        k * (a + 2.0 * g1 * g1), k * (2.0 * g1 * g2 + 2.0 * g3), k * (2.0 * g1 * g3 - 2.0 * g2),
        k * (2.0 * g2 * g1 - 2.0 * g3), k * (a + 2.0 * g2 * g2), k * (2.0 * g2 * g3 + 2.0 * g1),
        k * (2.0 * g3 * g1 + 2.0 * g2), k * (2.0 * g3 * g2 - 2.0 * g1), k * (a + 2.0 * g3 * g3),
    )  # fmt: skip


def rotation_angle(d: Mat3) -> float:
    """Principal rotation angle ϑ ∈ [0, π] of an attitude matrix (the angle of D̃ is the attitude error)."""
    c = 0.5 * (d[0] + d[4] + d[8] - 1.0)
    s = 0.5 * math.sqrt((d[5] - d[7]) ** 2 + (d[6] - d[2]) ** 2 + (d[1] - d[3]) ** 2)
    return math.atan2(s, c)


def r1(a: float) -> Mat3:
    """Passive elementary rotation about axis 1."""
    c, s = math.cos(a), math.sin(a)
    return (1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)


def r2(a: float) -> Mat3:
    """Passive elementary rotation about axis 2."""
    c, s = math.cos(a), math.sin(a)
    return (c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c)


def r3(a: float) -> Mat3:
    """Passive elementary rotation about axis 3."""
    c, s = math.cos(a), math.sin(a)
    return (c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)


def dcm_from_euler123(phi: float, theta: float, psi: float) -> Mat3:
    """D = R3(ψ) R2(θ) R1(φ): the 1-2-3 sequence of the guidance law (docs/vehicle-model.md §3)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return (
        cp * ct, cp * st * sf + sp * cf, -cp * st * cf + sp * sf,
        -sp * ct, -sp * st * sf + cp * cf, sp * st * cf + cp * sf,
        st, -ct * sf, ct * cf,
    )  # fmt: skip


def euler123_from_dcm(d: Mat3) -> Vec3:
    """(φ, θ, ψ) of D = R3(ψ) R2(θ) R1(φ); θ ∈ [−π/2, π/2]."""
    theta = math.asin(max(-1.0, min(1.0, d[6])))
    phi = math.atan2(-d[7], d[8])
    psi = math.atan2(-d[3], d[0])
    return (phi, theta, psi)


def dcm_from_euler_zyx(roll: float, pitch: float, yaw: float) -> Mat3:
    """D = R1(roll) R2(pitch) R3(yaw): MAVLink's ZYX yaw-pitch-roll."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return (
        cp * cy, cp * sy, -sp,
        sr * sp * cy - cr * sy, sr * sp * sy + cr * cy, sr * cp,
        cr * sp * cy + sr * sy, cr * sp * sy - sr * cy, cr * cp,
    )  # fmt: skip


def euler_zyx_from_dcm(d: Mat3) -> Vec3:
    """(roll, pitch, yaw) of D = R1(roll) R2(pitch) R3(yaw), as MAVLink's ATTITUDE reports them."""
    pitch = -math.asin(max(-1.0, min(1.0, d[2])))
    roll = math.atan2(d[5], d[8])
    yaw = math.atan2(d[1], d[0])
    return (roll, pitch, yaw)


def quat_from_euler_zyx(roll: float, pitch: float, yaw: float) -> Quat:
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_zyx_from_quat(q: Quat) -> Vec3:
    """:func:`euler_zyx_from_dcm` of :func:`dcm_from_quat`, computing only the five elements it reads."""
    w, x, y, z = q
    xx, yy, zz = x * x, y * y, z * z
    d0, d1, d2 = 1.0 - 2.0 * (yy + zz), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)
    d5, d8 = 2.0 * (y * z + w * x), 1.0 - 2.0 * (xx + yy)
    return (math.atan2(d5, d8), -math.asin(max(-1.0, min(1.0, d2))), math.atan2(d1, d0))


def yaw_from_quat(q: Quat) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def tilt_angle(d: Mat3) -> float:
    """Angle between body z and world z (down), from D's (3,3) element."""
    return math.acos(max(-1.0, min(1.0, d[8])))


def wrap_pi(a: float) -> float:
    """Angle wrapped to [−π, π)."""
    r = (a + math.pi) % (2.0 * math.pi) - math.pi
    return -math.pi if r >= math.pi else r  # the modulo can round up to exactly 2π just below −π

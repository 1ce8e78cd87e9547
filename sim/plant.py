"""Quadrotor plant: 6-DOF rigid body, four rotors with first-order lag, X mixer, gravity and ground contact.

Equations (NED world, FRD body, docs/conventions.md, Frames and attitude; the equations: docs/vehicle-model.md §7):
    ṙ = v,  v̇ = g e3 − (F/m) R(q) e3 + F_d/m,  q̇ = ½ q ⊗ (0, Ω),  Ω̇ = J⁻¹ (−Ω × JΩ + T + T_d)   (paper eq. 4)
    ω̇_i = (ω̄_i − ω_i) / T_m,  f_i = kf ω_i²,  (F, T) = mixer(f)

The rotor command ω̄ is held over a control period, so each rotor's speed has the closed form
ω_i(τ) = ω̄_i + (ω_i(0) − ω̄_i) e^{−τ/T_m}; the rigid body is integrated with RK4 sub-steps whose force and torque
are evaluated from those exact rotor speeds at every stage. The motor lag therefore acts inside the step (no
one-sample thrust delay, unlike IMAV-M), and the integrator's error is tested against scipy's solve_ivp.

Disturbances are held over the step. Ground: NED z = 0 is the ground plane; the vehicle cannot go below it. On
contact it stops (velocity and body rates zero) and sits level, keeping its heading.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.common.airframe import Airframe
from autopilot.common.linalg3 import ZERO3, Vec3, mat_vec
from autopilot.common.mixer import Rotors, wrench_from_thrusts
from autopilot.common.rotations import QUAT_IDENTITY, Quat, dcm_from_quat, quat_from_euler_zyx, yaw_from_quat


class PlantState(NamedTuple):
    position: Vec3 = ZERO3  # NED, m
    velocity: Vec3 = ZERO3  # NED, m/s
    q: Quat = QUAT_IDENTITY  # body-to-world
    omega: Vec3 = ZERO3  # body rates, rad/s (FRD)
    rotors: Rotors = (0.0, 0.0, 0.0, 0.0)  # rotor speeds, rad/s, PX4 order
    on_ground: bool = False


# Precise tuple types let the compiled build (build_support/compiled.py) do this arithmetic on unboxed doubles.
Body = tuple[float, float, float, float, float, float, float, float, float, float, float, float, float]
"""The 13 floats RK4 integrates: position, velocity (NED), attitude quaternion, body rates."""
Stage = tuple[float, float, float, float]
"""A stage's wrench: F/m and the Ω̇ forcing on each body axis."""
Transient = tuple[float, Vec3, float, Vec3]
"""The rotor transient's wrench coefficients (F1, T1, F2, T2) of E and E²."""


class StepResult(NamedTuple):
    state: PlantState
    specific_force: Vec3  # body frame, m/s², what an ideal accelerometer reads at the end of the step
    acceleration: Vec3  # NED, m/s², at the end of the step


def _rotor_nodes(dt: float, substeps: int, tm: float) -> tuple[float, ...]:
    """e^{−τ/T_m} at every RK4 stage time τ of every sub-step: 0, h/2, h, 3h/2, …, dt."""
    h = dt / substeps
    return tuple(math.exp(-(0.5 * h * k) / tm) for k in range(2 * substeps + 1))


def _quadrature_corrections(h: float, tm: float) -> tuple[float, float, float, float]:
    """What RK4 misses of the rotor transient over one sub-step starting at τ = 0.

    RK4 integrates an additive forcing f(τ) with Simpson's rule (exact only for cubics) and its second integral
    with weights h²/6 (f(0) + 2 f(h/2)). The rotor transient decays on the scale T_m, about one control period,
    which makes these rules the integrator's largest error. Returned: exact minus RK4 for ∫E and ∫E², and for the
    second integrals ∫(h − τ) E and ∫(h − τ) E², with E = e^{−τ/T_m}. Adding them makes the forcing's own
    contribution to Ω, v and the attitude exact; in sub-step k they scale by E(τ_k) and E(τ_k)².
    """
    out = []
    for t in (tm, 0.5 * tm):  # E and E² = e^{−τ/(T_m/2)}
        e1, em = math.exp(-h / t), math.exp(-0.5 * h / t)
        out.append((t * (1.0 - e1), h / 6.0 * (1.0 + 4.0 * em + e1)))
        out.append((t * h - t * t * (1.0 - e1), h * h / 6.0 * (1.0 + 2.0 * em)))
    (i1, s1), (ii1, r1), (i2, s2), (ii2, r2) = out
    return i1 - s1, i2 - s2, ii1 - r1, ii2 - r2


def _rk4_substep(y: Body, sa: Stage, sb: Stage, sc: Stage, k3: Vec3, fd: Vec3, h: float) -> Body:
    """One RK4 sub-step of position, velocity, attitude and rates ``y`` (13 floats), the stage wrenches ``sa``,
    ``sb`` (twice: the midpoint) and ``sc`` as (F/m, Ω̇ forcing per axis). Each stage: v̇ = g e3 − a R(q) e3 + F_d/m,
    q̇ = ½ q ⊗ (0, Ω), Ω̇ = J⁻¹(−Ω×JΩ + T + T_d); ``k3`` the inertia ratios of −Ω×JΩ, ``fd`` F_d/m + g e3."""
    px, py, pz, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz = y
    kx, ky, kz = k3
    fdx, fdy, fdz = fd
    hh = 0.5 * h
    h6 = h / 6.0
    a = sa[0]
    ax1 = -2.0 * a * (qx * qz + qw * qy) + fdx
    ay1 = -2.0 * a * (qy * qz - qw * qx) + fdy
    az1 = -a * (1.0 - 2.0 * (qx * qx + qy * qy)) + fdz
    qw1 = 0.5 * (-qx * wx - qy * wy - qz * wz)
    qx1 = 0.5 * (qw * wx + qy * wz - qz * wy)
    qy1 = 0.5 * (qw * wy - qx * wz + qz * wx)
    qz1 = 0.5 * (qw * wz + qx * wy - qy * wx)
    wx1 = kx * wy * wz + sa[1]
    wy1 = ky * wz * wx + sa[2]
    wz1 = kz * wx * wy + sa[3]
    # stage 2
    vx2, vy2, vz2 = vx + hh * ax1, vy + hh * ay1, vz + hh * az1
    rw, rx, ry, rz = qw + hh * qw1, qx + hh * qx1, qy + hh * qy1, qz + hh * qz1
    ox, oy, oz = wx + hh * wx1, wy + hh * wy1, wz + hh * wz1
    a = sb[0]
    ax2 = -2.0 * a * (rx * rz + rw * ry) + fdx
    ay2 = -2.0 * a * (ry * rz - rw * rx) + fdy
    az2 = -a * (1.0 - 2.0 * (rx * rx + ry * ry)) + fdz
    qw2 = 0.5 * (-rx * ox - ry * oy - rz * oz)
    qx2 = 0.5 * (rw * ox + ry * oz - rz * oy)
    qy2 = 0.5 * (rw * oy - rx * oz + rz * ox)
    qz2 = 0.5 * (rw * oz + rx * oy - ry * ox)
    wx2 = kx * oy * oz + sb[1]
    wy2 = ky * oz * ox + sb[2]
    wz2 = kz * ox * oy + sb[3]
    # stage 3
    vx3, vy3, vz3 = vx + hh * ax2, vy + hh * ay2, vz + hh * az2
    rw, rx, ry, rz = qw + hh * qw2, qx + hh * qx2, qy + hh * qy2, qz + hh * qz2
    ox, oy, oz = wx + hh * wx2, wy + hh * wy2, wz + hh * wz2
    ax3 = -2.0 * a * (rx * rz + rw * ry) + fdx
    ay3 = -2.0 * a * (ry * rz - rw * rx) + fdy
    az3 = -a * (1.0 - 2.0 * (rx * rx + ry * ry)) + fdz
    qw3 = 0.5 * (-rx * ox - ry * oy - rz * oz)
    qx3 = 0.5 * (rw * ox + ry * oz - rz * oy)
    qy3 = 0.5 * (rw * oy - rx * oz + rz * ox)
    qz3 = 0.5 * (rw * oz + rx * oy - ry * ox)
    wx3 = kx * oy * oz + sb[1]
    wy3 = ky * oz * ox + sb[2]
    wz3 = kz * ox * oy + sb[3]
    # stage 4
    vx4, vy4, vz4 = vx + h * ax3, vy + h * ay3, vz + h * az3
    rw, rx, ry, rz = qw + h * qw3, qx + h * qx3, qy + h * qy3, qz + h * qz3
    ox, oy, oz = wx + h * wx3, wy + h * wy3, wz + h * wz3
    a = sc[0]
    ax4 = -2.0 * a * (rx * rz + rw * ry) + fdx
    ay4 = -2.0 * a * (ry * rz - rw * rx) + fdy
    az4 = -a * (1.0 - 2.0 * (rx * rx + ry * ry)) + fdz
    qw4 = 0.5 * (-rx * ox - ry * oy - rz * oz)
    qx4 = 0.5 * (rw * ox + ry * oz - rz * oy)
    qy4 = 0.5 * (rw * oy - rx * oz + rz * ox)
    qz4 = 0.5 * (rw * oz + rx * oy - ry * ox)
    wx4 = kx * oy * oz + sc[1]
    wy4 = ky * oz * ox + sc[2]
    wz4 = kz * ox * oy + sc[3]
    return (
        px + h6 * (vx + 2.0 * (vx2 + vx3) + vx4),
        py + h6 * (vy + 2.0 * (vy2 + vy3) + vy4),
        pz + h6 * (vz + 2.0 * (vz2 + vz3) + vz4),
        vx + h6 * (ax1 + 2.0 * (ax2 + ax3) + ax4),
        vy + h6 * (ay1 + 2.0 * (ay2 + ay3) + ay4),
        vz + h6 * (az1 + 2.0 * (az2 + az3) + az4),
        qw + h6 * (qw1 + 2.0 * (qw2 + qw3) + qw4),
        qx + h6 * (qx1 + 2.0 * (qx2 + qx3) + qx4),
        qy + h6 * (qy1 + 2.0 * (qy2 + qy3) + qy4),
        qz + h6 * (qz1 + 2.0 * (qz2 + qz3) + qz4),
        wx + h6 * (wx1 + 2.0 * (wx2 + wx3) + wx4),
        wy + h6 * (wy1 + 2.0 * (wy2 + wy3) + wy4),
        wz + h6 * (wz1 + 2.0 * (wz2 + wz3) + wz4),
    )


def _rotor_quadrature(
    y: Body, e0: float, corr: tuple[float, float, float, float], wrench: Transient, m: float, j: Vec3
) -> Body:
    """What RK4 missed of the rotor transient over the sub-step starting at E = ``e0`` (the corrections of
    :func:`_quadrature_corrections`, ``wrench`` the transient's (F1, T1, F2, T2)), added to ``y``: thrust along
    R(q) e3 and torque on the rates, the attitude turned by its second integral."""
    px, py, pz, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz = y
    c1_0, c2_0, d1_0, d2_0 = corr
    F1, T1, F2, T2 = wrench
    jx, jy, jz = j
    q1c, q2c = c1_0 * e0, c2_0 * e0 * e0
    p1c, p2c = d1_0 * e0, d2_0 * e0 * e0
    wx += (T1[0] * q1c + T2[0] * q2c) / jx
    wy += (T1[1] * q1c + T2[1] * q2c) / jy
    wz += (T1[2] * q1c + T2[2] * q2c) / jz
    dv = -(F1 * q1c + F2 * q2c) / m
    dp = -(F1 * p1c + F2 * p2c) / m
    nx = 2.0 * (qx * qz + qw * qy)
    ny = 2.0 * (qy * qz - qw * qx)
    nz = 1.0 - 2.0 * (qx * qx + qy * qy)
    rx_, ry_, rz_ = (
        0.5 * (T1[0] * p1c + T2[0] * p2c) / jx,
        0.5 * (T1[1] * p1c + T2[1] * p2c) / jy,
        0.5 * (T1[2] * p1c + T2[2] * p2c) / jz,
    )
    return (
        px + dp * nx,
        py + dp * ny,
        pz + dp * nz,
        vx + dv * nx,
        vy + dv * ny,
        vz + dv * nz,
        qw - qx * rx_ - qy * ry_ - qz * rz_,
        qx + qw * rx_ + qy * rz_ - qz * ry_,
        qy + qw * ry_ - qx * rz_ + qz * rx_,
        qz + qw * rz_ + qx * ry_ - qy * rx_,
        wx,
        wy,
        wz,
    )


def _result(
    st: PlantState, y: Body, rotors: Rotors, a: float, fd: Vec3, force_dist: Vec3, m: float, g: float
) -> StepResult:
    """The state at the end of the step (resting on the ground if it reached it) and what an ideal accelerometer
    reads there; ``a`` the last stage's F/m."""
    px, py, pz, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz = y
    qn = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    q = (qw * qn, qx * qn, qy * qn, qz * qn)
    if pz >= 0.0:
        # Ground contact: the plane z = 0 stops the vehicle; it rests level on its legs, and the ground
        # carries what thrust does not, so the accelerometer reads −g along body z. A vehicle that was
        # already resting stays exactly where it was (friction holds it against small disturbances).
        if st.on_ground:
            new = PlantState(st.position, ZERO3, st.q, ZERO3, rotors, True)
        else:
            level = quat_from_euler_zyx(0.0, 0.0, yaw_from_quat(q))
            new = PlantState((px, py, 0.0), ZERO3, level, ZERO3, rotors, True)
        return StepResult(new, (0.0, 0.0, -g), ZERO3)
    fdx, fdy, fdz = fd
    acc = (
        -2.0 * a * (q[1] * q[3] + q[0] * q[2]) + fdx,
        -2.0 * a * (q[2] * q[3] - q[0] * q[1]) + fdy,
        -a * (1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])) + fdz,
    )
    fdb = mat_vec(dcm_from_quat(q), force_dist)
    spec = (fdb[0] / m, fdb[1] / m, fdb[2] / m - a)
    return StepResult(PlantState((px, py, pz), (vx, vy, vz), q, (wx, wy, wz), rotors, False), spec, acc)


class Plant:
    """Integrates :class:`PlantState` over a fixed period. Stateless apart from cached constants."""

    def __init__(self, airframe: Airframe, dt: float = 0.01, substeps: int = 1) -> None:
        if substeps < 1 or not dt > 0:
            raise ValueError("dt must be > 0 and substeps ≥ 1")
        self.airframe = airframe
        self.dt = dt
        self.substeps = substeps
        self._nodes = _rotor_nodes(dt, substeps, airframe.motor_time_constant)
        self._corrections = _quadrature_corrections(dt / substeps, airframe.motor_time_constant)

    def step(
        self,
        st: PlantState,
        command: Rotors,
        force_dist: Vec3 = ZERO3,
        torque_dist: Vec3 = ZERO3,
    ) -> StepResult:
        """Advance one period with rotor speed commands ``command`` (rad/s, clipped to [0, ω_max]).

        Written out on floats (a sub-step's four RK4 stages inline in :func:`_rk4_substep`): every flight runs it
        100 times a simulated second; tests/unit/sim/test_plant.py checks it against solve_ivp and conservation
        laws."""
        af = self.airframe
        wmax = af.omega_max
        kf = af.kf
        m = af.mass
        g = af.gravity
        jx, jy, jz = af.inertia
        r0 = st.rotors
        # Rotor i: ω_i = c_i + d_i E with E = e^{−τ/T_m}, so f_i = kf c_i² + 2 kf c_i d_i E + kf d_i² E² and the
        # wrench is W0 + W1 E + W2 E², with W_k the mixer applied to each coefficient (one mixer definition).
        c1, c2, c3, c4 = [0.0 if c < 0.0 else (wmax if c > wmax else c) for c in command]
        d1, d2, d3, d4 = r0[0] - c1, r0[1] - c2, r0[2] - c3, r0[3] - c4
        F0, T0 = wrench_from_thrusts(af, (kf * c1 * c1, kf * c2 * c2, kf * c3 * c3, kf * c4 * c4))
        k2 = 2.0 * kf
        F1, T1 = wrench_from_thrusts(af, (k2 * c1 * d1, k2 * c2 * d2, k2 * c3 * d3, k2 * c4 * d4))
        F2, T2 = wrench_from_thrusts(af, (kf * d1 * d1, kf * d2 * d2, kf * d3 * d3, kf * d4 * d4))
        fdx, fdy, fdz = force_dist[0] / m, force_dist[1] / m, force_dist[2] / m + g
        tdx, tdy, tdz = torque_dist
        nodes = self._nodes
        n = self.substeps
        h = self.dt / n
        corr = self._corrections
        # Stage wrench at the three RK4 times of each sub-step, as (a = F/m, Ω̇ forcing per axis).
        stage: list[Stage] = []
        for e in nodes:
            e2 = e * e
            stage.append(
                (
                    (F0 + F1 * e + F2 * e2) / m,
                    (T0[0] + T1[0] * e + T2[0] * e2 + tdx) / jx,
                    (T0[1] + T1[1] * e + T2[1] * e2 + tdy) / jy,
                    (T0[2] + T1[2] * e + T2[2] * e2 + tdz) / jz,
                )
            )
        y: Body = (*st.position, *st.velocity, *st.q, *st.omega)
        k3 = ((jy - jz) / jx, (jz - jx) / jy, (jx - jy) / jz)
        fd = (fdx, fdy, fdz)
        for k in range(n):
            y = _rk4_substep(y, stage[2 * k], stage[2 * k + 1], stage[2 * k + 2], k3, fd, h)
            # Exact quadrature of the rotor transient (see _quadrature_corrections), thrust along R(q) e3.
            y = _rotor_quadrature(y, nodes[2 * k], corr, (F1, T1, F2, T2), m, (jx, jy, jz))
        e = nodes[-1]
        rotors = (c1 + d1 * e, c2 + d2 * e, c3 + d3 * e, c4 + d4 * e)
        return _result(st, y, rotors, stage[-1][0], fd, force_dist, m, g)

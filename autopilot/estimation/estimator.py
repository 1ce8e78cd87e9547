"""State estimator for the "estimated" feedback mode: attitude, gyro bias, NED position and velocity.

Two coupled filters, both stepped once per HIL_SENSOR sample (fixed period ``dt``):

Attitude — a Mahony-style complementary filter on the body-to-world quaternion q with gyro-bias integral:

    predict:  q ← q ⊗ exp(dt (ω̄ − b))
    correct:  q ← exp(dt (kp_acc e_acc + kp_mag e_mag)) ⊗ q,   b ← b − dt D (ki_acc e_acc + ki_mag e_mag)

with ω̄ the mean of the last two gyro samples (trapezoid) and the two error vectors in world (NED) components:

- e_acc = u × r / max(|u|², g²), u = R(q) f the measured specific force rotated to NED and r the specific force it
  should be.
  The plant has no drag, so f = D (a − g e3) is not gravity in a manoeuvre; r = a − g e3 uses the kinematic
  acceleration a estimated by the position/velocity filter below (``use_gps_acceleration``). Since that filter's
  acceleration is a = u + g e3 + δa, e_acc ∝ u × δa: the GPS-observed residual δa is what turns the attitude.
  With ``use_gps_acceleration`` off, r = −g e3 (the classic accelerometer-as-gravity filter, for comparison).
- e_mag: only the horizontal part of the measured field rotated to NED, against the known field's horizontal
  direction; the error is a rotation about world down only, so magnetometer errors cannot tilt the estimate.

Position/velocity — per NED axis a 3-state Kalman filter on (position, velocity, δa), δa a random-walk acceleration
correction that absorbs what the rotated accelerometer gets wrong (mostly the attitude error: g × tilt). Propagated
with a = R(q) f + g e3 + δa, corrected with GPS position (lat/lon/alt → NED about ``home``) and velocity when a
HIL_GPS arrives, and with barometric altitude every step on the vertical axis. North and east share one covariance
(same model, same measurements), so only two 3×3 covariances are propagated.

When the attitude correction rotates q by δθ (world components), u changes by δθ × u; δa is reduced by the same
amount so that the filter's acceleration estimate a does not jump (an error-state reset): the correction moves the
acceleration residual from δa into the attitude rather than counting it twice.

Initialisation: attitude from the first accelerometer + magnetometer sample (TRIAD, assuming the vehicle is not
accelerating), bias zero; position and velocity at the first valid GPS fix.

Robustness: a sensor group (IMU, magnetometer, barometer, GPS) with a NaN, an infinity or an absurd magnitude is
ignored — the estimate is kept (a bad IMU sample is replaced by the last good one for propagation). The per-step
path uses plain floats only (no numpy), as the control kernels do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.common.compiled import python_class
from autopilot.common.failures import Unit
from autopilot.common.geo import GRAVITY, MAG_FIELD_NED, GeoPoint, geodetic_to_ned
from autopilot.common.linalg3 import Mat3, Vec3, cross, mat_add, mat_t_vec, mat_vec, norm, outer, scale
from autopilot.common.rotations import (
    QUAT_IDENTITY,
    Quat,
    dcm_from_quat,
    quat_from_dcm,
    quat_from_rotvec,
    quat_mul,
    quat_normalize,
)
from autopilot.common.simlink.messages import HilGps, HilSensor

# Plausibility limits: a field beyond these (or NaN/inf) makes its sensor group unusable for that step.
_ACCEL_LIMIT = 2000.0  # m/s²
_GYRO_LIMIT = 100.0  # rad/s
_MAG_LIMIT = 100.0  # gauss
_ALT_LIMIT = 1.0e5  # m AMSL
_VEL_LIMIT = 1000.0  # m/s
_POS_LIMIT = 1.0e6  # m from home (the local projection is meaningless beyond)


@python_class
@dataclass(frozen=True)
class EstimatorParams:
    # --- attitude (complementary filter) ---
    kp_acc: float = 2.0
    """Proportional gain of the tilt correction (roll/pitch from accelerometer vs. GPS-derived acceleration), rad/s
    per unit error (the error is the sine of the tilt error)."""
    ki_acc: float = 0.5
    """Integral gain of the gyro-bias estimate from the tilt error, rad/s² per unit error."""
    kp_mag: float = 2.0
    """Proportional gain of the heading correction from the horizontal magnetic field, rad/s per unit error."""
    ki_mag: float = 1.0
    """Integral gain of the gyro-bias estimate from the heading error, rad/s² per unit error."""
    use_gps_acceleration: bool = True
    """Compare the rotated specific force with a − g e3, a from the GPS-aided position/velocity filter. False: with
    −g e3 only (accelerometer taken as gravity; drifts in every manoeuvre of a drag-free vehicle)."""
    startup_time: float = 6.0
    """s after initialisation over which the raised start-up gains return to the nominal ones (fast initial
    convergence of the gyro bias, which starts at zero; 0 disables)."""
    startup_gain: float = 3.0
    """Attitude-gain multiplier k at initialisation, decaying linearly to 1 over ``startup_time`` (proportional
    gains × k, integral gains × k², which keeps the damping of the bias loop)."""
    bias_limit: float = 0.3
    """rad/s, bound on each gyro-bias component (anti-windup)."""
    mag_field: Vec3 = MAG_FIELD_NED
    """Known Earth magnetic field, NED components (gauss); only its horizontal direction is used."""
    gravity: float = GRAVITY
    """m/s²."""
    # --- position / velocity (Kalman filter) ---
    accel_noise: float = 0.02
    """m/s², σ per sample of the rotated accelerometer as an acceleration input (sensor noise plus what the
    attitude error adds)."""
    accel_error_walk: float = 0.05
    """m/s²/√s, random-walk density of the acceleration correction δa (how fast the attitude error may change)."""
    gps_position_noise: float = 0.011
    """m, σ of a GPS position component (sensor noise plus the 1e-7° / 1 mm wire quantisation)."""
    gps_velocity_noise: float = 0.05
    """m/s, σ of a GPS velocity component."""
    baro_noise: float = 0.05
    """m, σ of the barometric altitude."""
    initial_accel_error: float = 0.5
    """m/s², initial σ of δa."""
    # --- innovation gates (PX4's EKF2_BARO_GATE / EKF2_MAG_GATE idea) ---
    baro_gate: float = 5.0
    """σ: a barometric altitude whose innovation exceeds this many standard deviations of its prediction is not
    fused."""
    mag_gate: float = 0.35
    """rad: a magnetometer sample whose heading disagrees with the estimate by more than this (or whose strength is
    off by more than half the known field's) is not fused; in normal flight the heading error stays well under 1°."""
    reject_report: int = 10
    """consecutive rejected samples (0.1 s at 100 Hz) before a sensor counts as rejected (reported, health bit
    cleared); one good sample clears it."""
    mag_reset: int = 500
    """consecutive rejected magnetometer samples (5 s) after which the estimate, not the sensor, is taken to be
    wrong: the gate opens until the heading agrees again (EKF2's yaw reset, in spirit). The gate is also open during
    the start-up convergence."""


class EstimatedState(NamedTuple):
    position: Vec3  # NED, m, about home
    velocity: Vec3  # NED, m/s
    q: Quat  # body-to-world
    rates: Vec3  # bias-corrected gyro, rad/s (FRD)
    gyro_bias: Vec3  # rad/s
    valid: bool  # attitude and position initialised


def _imu_ok(s: HilSensor) -> bool:
    a, g = s.accel, s.gyro
    la, lg = _ACCEL_LIMIT, _GYRO_LIMIT
    return abs(a[0]) < la and abs(a[1]) < la and abs(a[2]) < la and abs(g[0]) < lg and abs(g[1]) < lg and abs(g[2]) < lg


def _mag_ok(m: Vec3) -> bool:
    return abs(m[0]) < _MAG_LIMIT and abs(m[1]) < _MAG_LIMIT and abs(m[2]) < _MAG_LIMIT


def _gps_ok(g: HilGps) -> bool:
    v = g.velocity
    lv = _VEL_LIMIT
    return (
        g.fix_type >= 3
        and abs(g.lat) <= 90.0
        and abs(g.lon) <= 360.0
        and abs(g.alt) < _ALT_LIMIT
        and abs(v[0]) < lv
        and abs(v[1]) < lv
        and abs(v[2]) < lv
    )


def triad(accel: Vec3, mag: Vec3, field: Vec3) -> Quat | None:
    """Attitude from one specific-force and one magnetometer sample, taking the specific force as −g (at rest).

    Down is exact (from the accelerometer); the magnetometer only fixes the heading. None if the vectors are
    degenerate (zero, or the field parallel to down).
    """
    down_b = scale(-1.0, accel)
    e_b = cross(down_b, mag)
    e_w = cross((0.0, 0.0, 1.0), field)
    nd, neb, new = norm(down_b), norm(e_b), norm(e_w)
    if not (nd > 1e-6 and neb > 1e-9 and new > 1e-9):
        return None
    t1b, t2b = scale(1.0 / nd, down_b), scale(1.0 / neb, e_b)
    t1w, t2w = (0.0, 0.0, 1.0), scale(1.0 / new, e_w)
    t3b, t3w = cross(t1b, t2b), cross(t1w, t2w)
    # D maps world to body: D t_iw = t_ib for the three orthonormal triad vectors.
    d = mat_add(mat_add(outer(t1b, t1w), outer(t2b, t2w)), outer(t3b, t3w))
    return quat_from_dcm(d)


class Estimator:
    def __init__(self, params: EstimatorParams, home: GeoPoint, dt: float) -> None:
        if not dt > 0:
            raise ValueError("dt must be positive")
        p = params
        self.params = p
        self.home = home
        self.dt = dt
        self.q: Quat = QUAT_IDENTITY
        self.bias: Vec3 = (0.0, 0.0, 0.0)
        self.attitude_ok = False
        self.position_ok = False
        self.time = 0.0  # s since attitude initialisation
        self._gyro: Vec3 = (0.0, 0.0, 0.0)  # last good IMU sample
        self._accel: Vec3 = (0.0, 0.0, -p.gravity)
        self._acc_ned: Vec3 = (0.0, 0.0, 0.0)  # last acceleration input R f + g e3, NED
        self.rates: Vec3 = (0.0, 0.0, 0.0)
        # Kalman states per axis: position, velocity, acceleration correction δa.
        self.pos = [0.0, 0.0, 0.0]
        self.vel = [0.0, 0.0, 0.0]
        self.dacc = [0.0, 0.0, 0.0]
        # Covariances (p00, p01, p02, p11, p12, p22): one for north and east together, one for down.
        self._ph = [0.0] * 6
        self._pv = [0.0] * 6
        h = 0.5 * dt * dt
        su2 = p.accel_noise**2
        self._q00, self._q01, self._q11 = su2 * h * h, su2 * h * dt, su2 * dt * dt
        self._q22 = p.accel_error_walk**2 * dt
        self._r_pos = p.gps_position_noise**2
        self._r_vel = p.gps_velocity_noise**2
        self._r_baro = p.baro_noise**2
        fh = (p.mag_field[0], p.mag_field[1])
        nh = math.hypot(*fh)
        if not nh > 0:
            raise ValueError("mag_field needs a horizontal component")
        self._mag_h = (fh[0] / nh, fh[1] / nh)
        self._g2 = p.gravity * p.gravity
        self._inv_g2 = 1.0 / self._g2
        self._field_norm = math.sqrt(sum(c * c for c in p.mag_field))
        self._mag_cos_gate = math.cos(p.mag_gate)
        self._rejects = {Unit.BARO: 0, Unit.MAG: 0}  # consecutive rejected samples
        self._mag_open = False
        self.ignore: frozenset[Unit] = frozenset()  # sensors the health monitor found failed (stuck): not fused

    # --- output -------------------------------------------------------------------------------------------------

    @property
    def valid(self) -> bool:
        return self.attitude_ok and self.position_ok

    @property
    def rejecting(self) -> set[Unit]:
        """The sensors the innovation gates have refused for ``reject_report`` samples in a row."""
        n = self.params.reject_report
        return {u for u, count in self._rejects.items() if count >= n}

    def state(self) -> EstimatedState:
        pos, vel = self.pos, self.vel
        return EstimatedState(
            (pos[0], pos[1], pos[2]), (vel[0], vel[1], vel[2]), self.q, self.rates, self.bias, self.valid
        )

    # --- one step -----------------------------------------------------------------------------------------------

    def update(self, sensor: HilSensor, gps: HilGps | None) -> EstimatedState:
        p = self.params
        dt = self.dt
        imu_ok = _imu_ok(sensor)
        mag = sensor.mag
        mag_ok = _mag_ok(mag)
        if not self.attitude_ok:
            return self._align(sensor, gps, imu_ok, mag_ok)

        if imu_ok:
            gyro, f = sensor.gyro, sensor.accel
        else:
            gyro, f = self._gyro, self._accel
        g0, gp = gyro, self._gyro
        b = self.bias
        # Attitude prediction, trapezoidal rate over the step.
        hd = 0.5 * dt
        step = ((g0[0] + gp[0] - 2.0 * b[0]) * hd, (g0[1] + gp[1] - 2.0 * b[1]) * hd, (g0[2] + gp[2] - 2.0 * b[2]) * hd)
        q = quat_mul(self.q, quat_from_rotvec(step))
        self._gyro, self._accel = gyro, f
        D = dcm_from_quat(q)
        u = mat_t_vec(D, f)  # specific force, NED
        a_prev = self._acc_ned
        self._acc_ned = (u[0], u[1], u[2] + p.gravity)

        if self.position_ok:
            self._predict_position(a_prev, hd)
            self._aid_baro(sensor)
            if gps is not None and _gps_ok(gps):
                self._aid_gps(gps)
        elif gps is not None and _gps_ok(gps):
            self._init_position(gps)

        # --- attitude correction (world components) ---
        k = 1.0
        if self.time < p.startup_time:
            k += (p.startup_gain - 1.0) * (1.0 - self.time / p.startup_time)
        self.time += dt
        ex, ey, ez = self._accel_error(u) if imu_ok else (0.0, 0.0, 0.0)
        mz = self._mag_error(D, mag) if mag_ok else 0.0  # magnetometer error about world down
        q, b = self._correct(q, b, D, u, (ex, ey, ez, mz), k)
        self.q, self.bias = q, b
        self.rates = (gyro[0] - b[0], gyro[1] - b[1], gyro[2] - b[2])
        pos, vel = self.pos, self.vel
        return EstimatedState((pos[0], pos[1], pos[2]), (vel[0], vel[1], vel[2]), q, self.rates, b, self.position_ok)

    def _align(self, sensor: HilSensor, gps: HilGps | None, imu_ok: bool, mag_ok: bool) -> EstimatedState:
        """Before the attitude is known: TRIAD from the accelerometer and the magnetometer, then the position from
        the first good GPS fix."""
        p = self.params
        if imu_ok and mag_ok:
            q0 = triad(sensor.accel, sensor.mag, p.mag_field)
            if q0 is not None:
                self.q = q0
                self.attitude_ok = True
                self._gyro, self._accel = sensor.gyro, sensor.accel
                self.rates = sensor.gyro
                D = dcm_from_quat(q0)
                u = mat_t_vec(D, sensor.accel)
                self._acc_ned = (u[0], u[1], u[2] + p.gravity)
        if self.attitude_ok and gps is not None and _gps_ok(gps):
            self._init_position(gps)
        return self.state()

    def _predict_position(self, a_prev: Vec3, hd: float) -> None:
        """Kalman prediction, trapezoidal acceleration input (this step's and the last step's NED acceleration)."""
        dt = self.dt
        pos, vel, dacc = self.pos, self.vel, self.dacc
        ax, ay, az = self._acc_ned
        h = hd * dt
        for i, (an, ap) in enumerate(((ax, a_prev[0]), (ay, a_prev[1]), (az, a_prev[2]))):
            acc = 0.5 * (an + ap) + dacc[i]
            pos[i] += vel[i] * dt + h * acc
            vel[i] += dt * acc
        self._predict(self._ph, dt, h)
        self._predict(self._pv, dt, h)

    def _aid_baro(self, sensor: HilSensor) -> None:
        """Barometric altitude (down = home.alt − pressure altitude), gated on its innovation."""
        p = self.params
        alt = sensor.pressure_alt
        if abs(alt) < _ALT_LIMIT:
            z = self.home.alt - alt
            innov = z - self.pos[2]
            if innov * innov <= p.baro_gate * p.baro_gate * (self._pv[0] + self._r_baro):
                self._rejects[Unit.BARO] = 0
                if Unit.BARO not in self.ignore:
                    self._update_axis(self._pv, 2, 0, z, self._r_baro)
            else:
                self._rejects[Unit.BARO] += 1

    def _aid_gps(self, gps: HilGps) -> None:
        n, e, d = geodetic_to_ned(self.home, GeoPoint(gps.lat, gps.lon, gps.alt))
        v = gps.velocity
        if abs(n) < _POS_LIMIT and abs(e) < _POS_LIMIT:
            self._update_horizontal(0, n, e, self._r_pos)
        self._update_horizontal(1, v[0], v[1], self._r_vel)
        self._update_axis(self._pv, 2, 0, d, self._r_pos)
        self._update_axis(self._pv, 2, 1, v[2], self._r_vel)

    def _accel_error(self, u: Vec3) -> Vec3:
        """The accelerometer's attitude error, world components."""
        p = self.params
        ux, uy, uz = u
        # Normalised by max(|u|², g²): Mahony's unit vectors near 1 g, a weaker correction when the specific
        # force is small (free fall: tilt unobservable), and a contraction of δa by the reset below for any |u|.
        uu = ux * ux + uy * uy + uz * uz
        w = 1.0 / uu if uu > self._g2 else self._inv_g2
        if p.use_gps_acceleration:
            if self.position_ok:
                rx, ry, rz = self.dacc  # u × (u + δa) = u × δa
                return ((uy * rz - uz * ry) * w, (uz * rx - ux * rz) * w, (ux * ry - uy * rx) * w)
            return (0.0, 0.0, 0.0)
        grav = p.gravity
        return (-uy * grav * w, ux * grav * w, 0.0)  # u × (−g e3)

    def _mag_error(self, D: Mat3, mag: Vec3) -> float:
        """The magnetometer's heading error about world down, 0 when it is rejected (gate, reset, plausibility)."""
        p = self.params
        mx, my, mzw = mat_t_vec(D, mag)
        nh = math.sqrt(mx * mx + my * my)
        strength = math.sqrt(nh * nh + mzw * mzw)
        if nh <= 1e-9:
            return 0.0
        hx, hy = self._mag_h
        agrees = (mx * hx + my * hy) / nh >= self._mag_cos_gate
        plausible = abs(strength - self._field_norm) <= 0.5 * self._field_norm
        if agrees:
            self._mag_open = False
        elif self._rejects[Unit.MAG] >= p.mag_reset:
            self._mag_open = True
        if plausible and (agrees or self._mag_open or self.time < p.startup_time):
            self._rejects[Unit.MAG] = 0
            if Unit.MAG not in self.ignore:
                return (mx * hy - my * hx) / nh
        else:
            self._rejects[Unit.MAG] += 1
        return 0.0

    def _correct(
        self, q: Quat, b: Vec3, D: Mat3, u: Vec3, err: tuple[float, float, float, float], k: float
    ) -> tuple[Quat, Vec3]:
        """Mahony's correction of the attitude and the gyro bias by the errors ``err`` (accelerometer ex, ey, ez and
        magnetometer mz) at gain scale ``k``."""
        p = self.params
        dt = self.dt
        ux, uy, uz = u
        ex, ey, ez, mz = err
        kpa, kpm = k * p.kp_acc, k * p.kp_mag
        cx, cy, cz = dt * kpa * ex, dt * kpa * ey, dt * (kpa * ez + kpm * mz)
        q = quat_normalize(quat_mul(quat_from_rotvec((cx, cy, cz)), q))
        if self.position_ok:
            # Keep a = u + g e3 + δa unchanged by the correction: u turns by c × u.
            dacc = self.dacc
            dacc[0] -= cy * uz - cz * uy
            dacc[1] -= cz * ux - cx * uz
            dacc[2] -= cx * uy - cy * ux
        k2 = k * k
        kia, kim = k2 * p.ki_acc, k2 * p.ki_mag
        eb = mat_vec(D, (kia * ex, kia * ey, kia * ez + kim * mz))
        lim = p.bias_limit
        return q, (
            min(lim, max(-lim, b[0] - dt * eb[0])),
            min(lim, max(-lim, b[1] - dt * eb[1])),
            min(lim, max(-lim, b[2] - dt * eb[2])),
        )

    # --- Kalman filter pieces -----------------------------------------------------------------------------------

    def _init_position(self, gps: HilGps) -> None:
        p = self.params
        n, e, d = geodetic_to_ned(self.home, GeoPoint(gps.lat, gps.lon, gps.alt))
        if not (abs(n) < _POS_LIMIT and abs(e) < _POS_LIMIT):
            return
        self.pos[:] = [n, e, d]
        self.vel[:] = list(gps.velocity)
        self.dacc[:] = [0.0, 0.0, 0.0]
        rp, rv, ra = p.gps_position_noise**2, p.gps_velocity_noise**2, p.initial_accel_error**2
        self._ph[:] = [rp, 0.0, 0.0, rv, 0.0, ra]
        self._pv[:] = [rp, 0.0, 0.0, rv, 0.0, ra]
        self.position_ok = True

    def _predict(self, P: list[float], dt: float, h: float) -> None:
        """P ← F P Fᵀ + Q, F = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]]."""
        p00, p01, p02, p11, p12, p22 = P
        r00 = p00 + dt * p01 + h * p02
        r01 = p01 + dt * p11 + h * p12
        r02 = p02 + dt * p12 + h * p22
        r11 = p11 + dt * p12
        r12 = p12 + dt * p22
        P[0] = r00 + dt * r01 + h * r02 + self._q00
        P[1] = r01 + dt * r02 + self._q01
        P[2] = r02
        P[3] = r11 + dt * r12 + self._q11
        P[4] = r12
        P[5] = p22 + self._q22

    @staticmethod
    def _gain(P: list[float], which: int, r: float) -> tuple[float, float, float]:
        """Kalman gain of a position (which = 0) or velocity (which = 1) measurement with variance ``r``, and the
        covariance update P ← (I − K H) P in place."""
        p00, p01, p02, p11, p12, p22 = P
        c0, c1, c2 = (p01, p11, p12) if which else (p00, p01, p02)
        s = 1.0 / (c1 + r if which else c0 + r)
        k0, k1, k2 = c0 * s, c1 * s, c2 * s
        P[0] = p00 - k0 * c0
        P[1] = p01 - k0 * c1
        P[2] = p02 - k0 * c2
        P[3] = p11 - k1 * c1
        P[4] = p12 - k1 * c2
        P[5] = p22 - k2 * c2
        return k0, k1, k2

    def _update_axis(self, P: list[float], axis: int, which: int, z: float, r: float) -> None:
        """Scalar update of one axis with a position (which = 0) or velocity (which = 1) measurement."""
        innov = z - (self.vel if which else self.pos)[axis]
        k0, k1, k2 = self._gain(P, which, r)
        self.pos[axis] += k0 * innov
        self.vel[axis] += k1 * innov
        self.dacc[axis] += k2 * innov

    def _update_horizontal(self, which: int, zn: float, ze: float, r: float) -> None:
        """North and east share their covariance, so one gain serves both."""
        src = self.vel if which else self.pos
        i_n, i_e = zn - src[0], ze - src[1]
        k0, k1, k2 = self._gain(self._ph, which, r)
        pos, vel, dacc = self.pos, self.vel, self.dacc
        pos[0] += k0 * i_n
        vel[0] += k1 * i_n
        dacc[0] += k2 * i_n
        pos[1] += k0 * i_e
        vel[1] += k1 * i_e
        dacc[1] += k2 * i_e

"""Sensor models: IMU (gyro with bias and random walk, accelerometer), magnetometer, barometer, GPS.

Noise figures are IMAV-M's (docs/vehicle-model.md §2) where it has them; the rest are stated here. Each noise source has
its own seeded RNG stream, so adding or disabling one sensor does not change another's samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.common.compiled import python_class
from autopilot.common.geo import MAG_FIELD_NED, GeoPoint, ned_to_geodetic, pressure_from_altitude
from autopilot.common.linalg3 import Vec3
from sim.noise import NoiseStream
from sim.plant import StepResult


@python_class
@dataclass(frozen=True)
class SensorParams:
    gyro_noise: float = 0.001  # rad/s, σ per sample
    gyro_bias: Vec3 = (0.02, -0.01, 0.05)  # rad/s, initial bias
    gyro_bias_walk: float = 1e-4  # rad/s/√s, bias random walk
    accel_noise: float = 0.0039  # m/s², σ
    mag_noise: float = 0.002  # gauss, σ
    mag_field: Vec3 = MAG_FIELD_NED  # gauss
    baro_noise: float = 0.05  # m, σ of pressure altitude
    temperature: float = 20.0  # °C
    gps_rate_hz: float = 10.0
    gps_position_noise: float = 0.01  # m, σ per axis (IMAV-M)
    gps_velocity_noise: float = 0.05  # m/s, σ per axis
    gps_satellites: int = 12
    seed: int = 1


class ImuSample(NamedTuple):
    accel: Vec3  # m/s², body FRD specific force
    gyro: Vec3  # rad/s
    mag: Vec3  # gauss, body
    pressure_alt: float  # m AMSL
    abs_pressure: float  # hPa
    temperature: float


class GpsSample(NamedTuple):
    position: GeoPoint
    velocity: Vec3  # NED, m/s
    eph: float  # m
    epv: float  # m


class Sensors:
    def __init__(self, p: SensorParams, home: GeoPoint, dt: float) -> None:
        self.p = p
        self.home = home
        self.dt = dt
        seed = p.seed
        self._gyro = NoiseStream(f"{seed}/gyro", p.gyro_noise)
        self._walk = NoiseStream(f"{seed}/gyro_walk", p.gyro_bias_walk * math.sqrt(dt))
        self._accel = NoiseStream(f"{seed}/accel", p.accel_noise)
        self._mag = NoiseStream(f"{seed}/mag", p.mag_noise)
        self._baro = NoiseStream(f"{seed}/baro", p.baro_noise)
        self._gps_pos = NoiseStream(f"{seed}/gps_pos", p.gps_position_noise)
        self._gps_vel = NoiseStream(f"{seed}/gps_vel", p.gps_velocity_noise)
        self.gyro_bias = p.gyro_bias
        self._gps_period_us = round(1e6 / p.gps_rate_hz) if p.gps_rate_hz > 0 else 0
        self._gps_next_us = 0

    def imu(self, r: StepResult) -> ImuSample:
        p, st = self.p, r.state
        walk = self._walk.next()
        b = self.gyro_bias
        # the sample carries the bias after this step's walk, and gyro_bias is that same bias
        b = self.gyro_bias = (b[0] + walk[0], b[1] + walk[1], b[2] + walk[2])
        gn = self._gyro.next()
        w = st.omega
        gyro = (w[0] + b[0] + gn[0], w[1] + b[1] + gn[1], w[2] + b[2] + gn[2])
        an = self._accel.next()
        sf = r.specific_force
        accel = (sf[0] + an[0], sf[1] + an[1], sf[2] + an[2])
        # the field in body axes, D(q) m: dcm_from_quat and mat_vec written out (the same operations)
        qw, x, y, z = st.q
        xx, yy, zz = x * x, y * y, z * z
        xy, xz, yz = x * y, x * z, y * z
        wx, wy, wz = qw * x, qw * y, qw * z
        f0, f1, f2 = p.mag_field
        mn = self._mag.next()
        mag = (
            (1.0 - 2.0 * (yy + zz)) * f0 + 2.0 * (xy + wz) * f1 + 2.0 * (xz - wy) * f2 + mn[0],
            2.0 * (xy - wz) * f0 + (1.0 - 2.0 * (xx + zz)) * f1 + 2.0 * (yz + wx) * f2 + mn[1],
            2.0 * (xz + wy) * f0 + 2.0 * (yz - wx) * f1 + (1.0 - 2.0 * (xx + yy)) * f2 + mn[2],
        )
        alt = self.home.alt - st.position[2] + self._baro.next()[0]
        return ImuSample(accel, gyro, mag, alt, pressure_from_altitude(alt), p.temperature)

    def gps_due(self, time_usec: int) -> bool:
        """True at the first step at or after each GPS period (any control period works)."""
        if self._gps_period_us <= 0 or time_usec < self._gps_next_us:
            return False
        self._gps_next_us += self._gps_period_us * (1 + (time_usec - self._gps_next_us) // self._gps_period_us)
        return True

    def gps(self, r: StepResult) -> GpsSample:
        p, st = self.p, r.state
        pn = self._gps_pos.next()
        vn = self._gps_vel.next()
        pos = st.position
        geo = ned_to_geodetic(self.home, pos[0] + pn[0], pos[1] + pn[1], pos[2] + pn[2])
        vel = (st.velocity[0] + vn[0], st.velocity[1] + vn[1], st.velocity[2] + vn[2])
        return GpsSample(geo, vel, max(p.gps_position_noise, 0.01), max(p.gps_position_noise, 0.01))

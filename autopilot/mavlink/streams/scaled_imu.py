"""SCALED_IMU (26): the last HIL_SENSOR in MAVLink's integer units, as PX4's SCALED_IMU.hpp scales them.

Accelerometer mG (specific force / standard gravity 9.80665 m/s², ×1000), gyro mrad/s, magnetometer mgauss,
temperature cdegC; each clamped to int16, a missing (NaN) value sent as 0. Nothing is sent before the first sample.
"""

import math

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream

STANDARD_GRAVITY = 9.80665  # m/s² per G (MAVLink's mG; PX4's CONSTANTS_ONE_G)


def i16(x: float) -> int:
    """An int16 field: rounded and clamped; NaN (a sensor that is off) → 0."""
    if math.isnan(x):
        return 0
    return round(max(-32768.0, min(32767.0, x)))


def send(mav, t) -> bool:
    if t.imu is None:
        return False
    s = t.imu
    acc = [i16(a * 1000.0 / STANDARD_GRAVITY) for a in s.accel]
    gyro = [i16(w * 1000.0) for w in s.gyro]
    mag = [i16(b * 1000.0) for b in s.mag]
    mav.scaled_imu_send(s.time_usec // 1000, *acc, *gyro, *mag, i16(s.temperature * 100.0))
    return True


# PX4 streams SCALED_IMU only on its USB (CONFIG) link: on request only here.
STREAM = Stream("SCALED_IMU", m.MAVLINK_MSG_ID_SCALED_IMU, 0.0, 0.0, send)

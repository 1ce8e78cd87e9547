"""HIGHRES_IMU (105): the last HIL_SENSOR the flight controller stepped with, in SI units (PX4's HIGHRES_IMU.hpp).

Accelerometer m/s² (specific force, body FRD: about (0, 0, −9.81) at rest), gyro rad/s, magnetometer gauss, absolute
pressure hPa, pressure altitude m, temperature °C. ``fields_updated`` is the sample's HIL_SENSOR bit set (the same
bit layout, HIGHRES_IMU_UPDATED_*): a sensor that is off shows as cleared bits and NaN. Nothing is sent before the
first sample.
"""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    if t.imu is None:
        return False
    s = t.imu
    mav.highres_imu_send(
        s.time_usec, *s.accel, *s.gyro, *s.mag, s.abs_pressure, 0.0, s.pressure_alt, s.temperature, s.updated & 0xFFFF
    )
    return True


# PX4: ONBOARD 50 Hz, not in the NORMAL set (on request only on the ground-station link).
STREAM = Stream("HIGHRES_IMU", m.MAVLINK_MSG_ID_HIGHRES_IMU, 0.0, 50.0, send)

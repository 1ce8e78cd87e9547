"""SCALED_PRESSURE (29): the barometer of the last HIL_SENSOR (PX4's SCALED_PRESSURE.hpp).

Absolute pressure hPa (ISA at the vehicle's altitude: about 955 hPa at the default home, 488 m AMSL), differential
pressure 0 hPa (a multicopter has no airspeed sensor), temperature cdegC. Nothing is sent before the first sample.
"""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.scaled_imu import i16
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    if t.imu is None:
        return False
    s = t.imu
    mav.scaled_pressure_send(s.time_usec // 1000, s.abs_pressure, 0.0, i16(s.temperature * 100.0))
    return True


# Not in any of PX4's default stream sets: on request only.
STREAM = Stream("SCALED_PRESSURE", m.MAVLINK_MSG_ID_SCALED_PRESSURE, 0.0, 0.0, send)

"""ORBIT_EXECUTION_STATUS (360): the orbit flown, only while in ORBIT mode (PX4 mavlink streams ORBIT_EXECUTION_STATUS,
sent from the orbit task's orbit_status: signed radius, MAV_FRAME_GLOBAL centre in degE7, altitude AMSL)."""

from autopilot.common.geo import ned_to_geodetic
from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    if t.orbit is None:  # PX4 publishes orbit_status only while the orbit task runs
        return False
    o = t.orbit
    c = ned_to_geodetic(t.home, *o.center)
    mav.orbit_execution_status_send(
        t.time_boot_ms * 1000, o.signed_radius, m.MAV_FRAME_GLOBAL, round(c.lat * 1e7), round(c.lon * 1e7), c.alt
    )
    return True


# PX4 mavlink_main.cpp: 2 Hz in the NORMAL set, 5 Hz in ONBOARD
STREAM = Stream("ORBIT_EXECUTION_STATUS", m.MAVLINK_MSG_ID_ORBIT_EXECUTION_STATUS, 2.0, 5.0, send)

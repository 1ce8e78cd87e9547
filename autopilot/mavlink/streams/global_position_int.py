"""GLOBAL_POSITION_INT (33): lat/lon degE7, AMSL and relative altitude mm, velocity cm/s, heading cdeg."""

import math

from autopilot.common.geo import ned_to_geodetic
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.rotations import yaw_from_quat
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    g = ned_to_geodetic(t.home, *t.position)
    v = t.velocity
    heading = round(math.degrees(yaw_from_quat(t.q)) % 360.0 * 100.0) % 36000
    mav.global_position_int_send(
        t.time_boot_ms,
        round(g.lat * 1e7),
        round(g.lon * 1e7),
        round(g.alt * 1000),
        round(-t.position[2] * 1000),
        round(v[0] * 100),
        round(v[1] * 100),
        round(v[2] * 100),
        heading,
    )
    return True


STREAM = Stream("GLOBAL_POSITION_INT", m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 5.0, 50.0, send)

"""GPS_RAW_INT (24): a 3D fix at the vehicle's position.

The simulated world has no geoid: its altitudes are the one height, so the WGS84 ellipsoid altitude (the
extension field alt_ellipsoid, which PX4 fills and MAVSDK's raw_gps reads) equals the AMSL one (a geoid
separation of 0 m)."""

import math

from autopilot.common.geo import ned_to_geodetic
from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    g = ned_to_geodetic(t.home, *t.position)
    v = t.velocity
    cog = round(math.degrees(math.atan2(v[1], v[0])) % 360.0 * 100.0) % 36000
    mav.gps_raw_int_send(
        t.time_boot_ms * 1000,
        m.GPS_FIX_TYPE_3D_FIX,
        round(g.lat * 1e7),
        round(g.lon * 1e7),
        round(g.alt * 1000),
        80,
        120,
        round(math.hypot(v[0], v[1]) * 100),
        cog,
        12,
        round(g.alt * 1000),
    )
    return True


STREAM = Stream("GPS_RAW_INT", m.MAVLINK_MSG_ID_GPS_RAW_INT, 5.0, 5.0, send)

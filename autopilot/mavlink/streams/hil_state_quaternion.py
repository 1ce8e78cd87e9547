"""HIL_STATE_QUATERNION (115): the state on request only (MAVSDK's ``ground_truth``)."""

from autopilot.common.geo import ned_to_geodetic
from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    g = ned_to_geodetic(t.home, *t.position)
    v = t.velocity
    mav.hil_state_quaternion_send(
        t.time_boot_ms * 1000,
        list(t.q),
        *t.rates,
        round(g.lat * 1e7),
        round(g.lon * 1e7),
        round(g.alt * 1000),
        round(v[0] * 100),
        round(v[1] * 100),
        round(v[2] * 100),
        0,
        0,
        0,
        0,
        0,
        0,
    )
    return True


STREAM = Stream("HIL_STATE_QUATERNION", m.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 0.0, 0.0, send)

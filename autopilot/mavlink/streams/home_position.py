"""HOME_POSITION (242): the origin of the local frame (also sent on request and when it changes)."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    h = t.home
    mav.home_position_send(
        round(h.lat * 1e7),
        round(h.lon * 1e7),
        round(h.alt * 1000),
        0.0,
        0.0,
        0.0,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        t.time_boot_ms * 1000,
    )
    return True


STREAM = Stream("HOME_POSITION", m.MAVLINK_MSG_ID_HOME_POSITION, 0.5, 0.5, send)

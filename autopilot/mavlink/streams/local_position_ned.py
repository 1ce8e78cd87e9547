"""LOCAL_POSITION_NED (32): position and velocity about home."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    mav.local_position_ned_send(t.time_boot_ms, *t.position, *t.velocity)
    return True


STREAM = Stream("LOCAL_POSITION_NED", m.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 1.0, 30.0, send)

"""ATTITUDE_QUATERNION (31)."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    mav.attitude_quaternion_send(t.time_boot_ms, *t.q, *t.rates, [0.0, 0.0, 0.0, 0.0])
    return True


STREAM = Stream("ATTITUDE_QUATERNION", m.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, 10.0, 50.0, send)

"""ATTITUDE_QUATERNION (31)."""

from autopilot.mavlink.streams.stream import Stream

from pymavlink.dialects.v20 import common as m  # isort: skip


def send(mav, t) -> None:
    mav.attitude_quaternion_send(t.time_boot_ms, *t.q, *t.rates, [0.0, 0.0, 0.0, 0.0])


STREAM = Stream("ATTITUDE_QUATERNION", m.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, 10.0, 50.0, send)

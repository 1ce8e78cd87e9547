"""ATTITUDE (30): ZYX roll, pitch, yaw of NED/FRD and body rates."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.common.rotations import euler_zyx_from_quat
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    roll, pitch, yaw = euler_zyx_from_quat(t.q)
    mav.attitude_send(t.time_boot_ms, roll, pitch, yaw, *t.rates)
    return True


STREAM = Stream("ATTITUDE", m.MAVLINK_MSG_ID_ATTITUDE, 15.0, 100.0, send)

"""ATTITUDE (30): ZYX roll, pitch, yaw of NED/FRD and body rates."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.common.rotations import euler_zyx_from_quat
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> None:
    roll, pitch, yaw = euler_zyx_from_quat(t.q)
    mav.attitude_send(t.time_boot_ms, roll, pitch, yaw, *t.rates)


STREAM = Stream("ATTITUDE", m.MAVLINK_MSG_ID_ATTITUDE, 15.0, 100.0, send)

"""MISSION_CURRENT (42): current item, total and mission state (also sent on every change)."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    mav.mission_current_send(t.mission_seq, t.mission_total, t.mission_state, 0)
    return True


STREAM = Stream("MISSION_CURRENT", m.MAVLINK_MSG_ID_MISSION_CURRENT, 1.0, 1.0, send)

"""EXTENDED_SYS_STATE (245): landed state; VTOL state undefined for a multicopter."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    mav.extended_sys_state_send(m.MAV_VTOL_STATE_UNDEFINED, int(t.landed))
    return True


STREAM = Stream("EXTENDED_SYS_STATE", m.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 1.0, 5.0, send)

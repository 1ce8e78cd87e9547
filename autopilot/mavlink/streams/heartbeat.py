"""HEARTBEAT (0): PX4 identity, custom_mode layout and base_mode flags as PX4's HEARTBEAT.hpp sets them."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream


def base_mode(armed: bool) -> int:
    flags = (
        m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        | m.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        | m.MAV_MODE_FLAG_STABILIZE_ENABLED
        | m.MAV_MODE_FLAG_GUIDED_ENABLED
        | m.MAV_MODE_FLAG_AUTO_ENABLED
    )
    return flags | (m.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)


def send(mav, t) -> bool:
    if t.failsafe:
        state = m.MAV_STATE_CRITICAL
    else:
        state = m.MAV_STATE_ACTIVE if t.armed else m.MAV_STATE_STANDBY
    mav.heartbeat_send(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_PX4, base_mode(t.armed), t.mode.custom_mode, state)
    return True


STREAM = Stream("HEARTBEAT", m.MAVLINK_MSG_ID_HEARTBEAT, 1.0, 1.0, send)

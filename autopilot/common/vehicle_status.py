"""What a ground station reads from a vehicle's HEARTBEAT and SYS_STATUS: the one decode the fleet code, the SITL
launcher and the dashboards share.

Only an autopilot's HEARTBEAT speaks for the vehicle: cameras, gimbals, companion computers and ground stations
send MAV_AUTOPILOT_INVALID. The pre-arm state is SYS_STATUS's MAV_SYS_STATUS_PREARM_CHECK health bit, which PX4
sets while arming would be allowed (and this vehicle likewise, autopilot/mavlink/streams/sys_status.py).
"""

from __future__ import annotations

from typing import Any, NamedTuple

from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import px4_mode_name


class Heartbeat(NamedTuple):
    autopilot: int  # MAV_AUTOPILOT
    vehicle_type: int  # MAV_TYPE
    base_mode: int
    custom_mode: int
    system_status: int  # MAV_STATE
    armed: bool  # base_mode's MAV_MODE_FLAG_SAFETY_ARMED
    mode: str | None  # the PX4 mode name of custom_mode; None for another autopilot or a mode PX4 does not have


def autopilot_heartbeat(msg: Any) -> Heartbeat | None:
    """The decoded HEARTBEAT of an autopilot; None for any other message or another component's heartbeat."""
    if msg.get_type() != "HEARTBEAT" or msg.autopilot == m.MAV_AUTOPILOT_INVALID:
        return None
    name = px4_mode_name(msg.custom_mode) if msg.autopilot == m.MAV_AUTOPILOT_PX4 else None
    armed = bool(msg.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
    return Heartbeat(msg.autopilot, msg.type, msg.base_mode, msg.custom_mode, msg.system_status, armed, name)


def armable(msg: Any) -> bool | None:
    """Whether a SYS_STATUS reports the pre-arm checks passing; None for any other message."""
    if msg.get_type() != "SYS_STATUS":
        return None
    return bool(msg.onboard_control_sensors_health & m.MAV_SYS_STATUS_PREARM_CHECK)

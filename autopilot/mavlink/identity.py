"""What the vehicle says it is and can do: AUTOPILOT_VERSION (sent on request, as PX4 does).

Claim only what is implemented: MAVSDK and QGC choose protocols from these bits.
"""

from __future__ import annotations

from typing import Any

from autopilot.common.mavlink_dialect import common as m

FIRMWARE_VERSION = (0 << 24) | (1 << 16) | (0 << 8) | 255  # 0.1.0 official
CAPABILITIES = (
    m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | m.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | m.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | m.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | m.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | m.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | m.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | m.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | m.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
)


def send_autopilot_version(mav: Any, sysid: int, ftp: bool = False) -> None:
    """``ftp``: MAVLink FTP is served (QGC then downloads the parameters as @PARAM/param.pck)."""
    capabilities = CAPABILITIES | (m.MAV_PROTOCOL_CAPABILITY_FTP if ftp else 0)
    mav.autopilot_version_send(capabilities, FIRMWARE_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, sysid)

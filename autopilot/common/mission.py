"""Mission items as they travel over MAVLink (vehicle and ground station alike) and their validation.

Items are stored exactly as received (frame, command, params, x/y/z), so a download echoes them unchanged. x/y are
kept as MISSION_ITEM_INT integers: degE7 in global frames, metres × 1e4 in MAV_FRAME_LOCAL_NED; a float
MISSION_ITEM is converted on arrival.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from autopilot.common.command_checks import INT32_MAX, first_unused_set, invalid_param_result
from autopilot.common.mavlink_dialect import common as m

GLOBAL_FRAMES = (
    m.MAV_FRAME_GLOBAL,
    m.MAV_FRAME_GLOBAL_INT,
    m.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
)
RELATIVE_FRAMES = (m.MAV_FRAME_GLOBAL_RELATIVE_ALT, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
NAV_FRAMES = (*GLOBAL_FRAMES, m.MAV_FRAME_LOCAL_NED)
# Items with a position (PX4's mavlink_mission.cpp takes these in global frames; NAV_LOITER_TURNS and every other
# positional command are UNSUPPORTED there, and here).
NAV_COMMANDS = (
    m.MAV_CMD_NAV_WAYPOINT,
    m.MAV_CMD_NAV_TAKEOFF,
    m.MAV_CMD_NAV_LAND,
    m.MAV_CMD_NAV_LOITER_TIME,
    m.MAV_CMD_NAV_LOITER_UNLIM,
    m.MAV_CMD_DO_SET_ROI_LOCATION,
)
# Payload items PX4 sequences (sent to a camera or gimbal component, passed at once): this vehicle has neither, so
# each is passed with a status text saying what it did not do. Name for that text.
PAYLOAD_COMMANDS = {
    m.MAV_CMD_IMAGE_START_CAPTURE: "image capture",
    m.MAV_CMD_IMAGE_STOP_CAPTURE: "image capture stop",
    m.MAV_CMD_VIDEO_START_CAPTURE: "video capture",
    m.MAV_CMD_VIDEO_STOP_CAPTURE: "video capture stop",
    m.MAV_CMD_DO_SET_CAM_TRIGG_DIST: "camera trigger distance",
    m.MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL: "camera trigger interval",
    m.MAV_CMD_DO_TRIGGER_CONTROL: "camera trigger",
    m.MAV_CMD_DO_DIGICAM_CONTROL: "camera control",
    m.MAV_CMD_SET_CAMERA_MODE: "camera mode",
    m.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW: "gimbal pitch/yaw",
    m.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: "gimbal config",
    m.MAV_CMD_DO_MOUNT_CONTROL: "mount control",
    m.MAV_CMD_DO_MOUNT_CONFIGURE: "mount config",
}
# Items without a position (PX4: frame MAV_FRAME_MISSION; their frame is not checked here, so a
# COMPONENT_ARM_DISARM item in a global frame is accepted, as PX4 accepts it).
OTHER_COMMANDS = (
    m.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    m.MAV_CMD_DO_CHANGE_SPEED,
    m.MAV_CMD_NAV_DELAY,
    m.MAV_CMD_DO_JUMP,
    m.MAV_CMD_DO_SET_ROI_NONE,
    m.MAV_CMD_DO_VTOL_TRANSITION,
    m.MAV_CMD_DO_LAND_START,
    m.MAV_CMD_COMPONENT_ARM_DISARM,
    m.MAV_CMD_DO_SET_ACTUATOR,
    *PAYLOAD_COMMANDS,
)
FORCE_MAGIC = 21196  # COMPONENT_ARM_DISARM param2 that forces arming/disarming (PX4, MAVSDK kill)
ACTUATOR_SET_INT_SCALE = 1e7  # DO_SET_ACTUATOR's int x/y (MISSION_ITEM_INT, COMMAND_INT): value × 1e7
MAX_JUMP_REPEAT = 10000
MAX_ITEMS = 1000


class MissionItem(NamedTuple):
    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int  # degE7, or m × 1e4 in LOCAL_NED
    y: int
    z: float
    mission_type: int = 0


def from_message(msg) -> MissionItem:
    """A MISSION_ITEM_INT or (float) MISSION_ITEM as a stored item."""
    if msg.get_type() == "MISSION_ITEM":
        scale = 1e4 if msg.frame == m.MAV_FRAME_LOCAL_NED else 1e7
        x = round(msg.x * scale) if math.isfinite(msg.x) else 0
        y = round(msg.y * scale) if math.isfinite(msg.y) else 0
    else:
        x, y = msg.x, msg.y
    return MissionItem(
        msg.seq,
        msg.frame,
        msg.command,
        msg.current,
        msg.autocontinue,
        msg.param1,
        msg.param2,
        msg.param3,
        msg.param4,
        x,
        y,
        msg.z,
        getattr(msg, "mission_type", 0),
    )


def float_xy(item: MissionItem) -> tuple[float, float]:
    scale = 1e-4 if item.frame == m.MAV_FRAME_LOCAL_NED else 1e-7
    return item.x * scale, item.y * scale


def actuator_set_values(params: Sequence[float], int_xy: bool) -> tuple[float, ...]:
    """DO_SET_ACTUATOR's six values from params 1-6 (NaN: unchanged; int x/y: × 1e-7, INT32_MAX unchanged)."""

    def xy(v: float) -> float:
        if not int_xy:
            return v
        return math.nan if v == INT32_MAX else v / ACTUATOR_SET_INT_SCALE

    return (*params[:4], xy(params[4]), xy(params[5]))


def actuator_set_result(params: Sequence[float], int_xy: bool) -> int:
    """MAV_MISSION_RESULT of DO_SET_ACTUATOR's parameters: each value in [−1, 1] or unset, actuator set index
    (param7) 0, the only one (PX4's offset of 6 per index needs more than six outputs of that kind)."""
    for i, v in enumerate(actuator_set_values(params, int_xy)):
        if not (math.isnan(v) or -1.0 <= v <= 1.0):
            return invalid_param_result(i + 1)
    if not (math.isnan(params[6]) or params[6] == 0.0):
        return m.MAV_MISSION_INVALID_PARAM7
    return m.MAV_MISSION_ACCEPTED


def unused_param_set(item: MissionItem) -> int:
    """The first slot (1-7) that carries a value the item's command does not use, else 0 (PX4 answers
    MAV_MISSION_INVALID_PARAMn). x/y/z count as parameters only in MAV_FRAME_MISSION, elsewhere they are a
    position."""
    xyz = (item.x, item.y, item.z) if item.frame == m.MAV_FRAME_MISSION else None
    return first_unused_set(item.command, (item.param1, item.param2, item.param3, item.param4), xyz, int_xy=True)


def validate(item: MissionItem) -> int:
    """MAV_MISSION_RESULT for one item: ACCEPTED, or the reason it is refused at upload."""
    if item.command not in NAV_COMMANDS + OTHER_COMMANDS:
        return m.MAV_MISSION_UNSUPPORTED
    slot = unused_param_set(item)
    if slot:
        return invalid_param_result(slot)
    if item.command in NAV_COMMANDS:
        if item.frame not in NAV_FRAMES:
            return m.MAV_MISSION_UNSUPPORTED_FRAME
        if item.frame in GLOBAL_FRAMES:
            lat, lon = float_xy(item)
            if not -90.0 <= lat <= 90.0:
                return m.MAV_MISSION_INVALID_PARAM5_X
            if not -180.0 <= lon <= 180.0:
                return m.MAV_MISSION_INVALID_PARAM6_Y
        if not math.isfinite(item.z) and item.command != m.MAV_CMD_NAV_LAND:
            return m.MAV_MISSION_INVALID_PARAM7
        if item.command in (m.MAV_CMD_NAV_WAYPOINT, m.MAV_CMD_NAV_LOITER_TIME):
            hold = item.param1
            if math.isfinite(hold) and hold < 0:
                return m.MAV_MISSION_INVALID_PARAM1
        if item.command == m.MAV_CMD_NAV_WAYPOINT and math.isfinite(item.param2) and item.param2 < 0:
            return m.MAV_MISSION_INVALID_PARAM2
    elif item.command == m.MAV_CMD_DO_CHANGE_SPEED and not (math.isfinite(item.param2) and -2 <= item.param2 <= 100):
        return m.MAV_MISSION_INVALID_PARAM2
    elif item.command == m.MAV_CMD_NAV_DELAY and not (math.isfinite(item.param1) and item.param1 >= 0):
        return m.MAV_MISSION_INVALID_PARAM1  # −1 (a time of day) is not kept: there is no clock of day here
    elif item.command == m.MAV_CMD_COMPONENT_ARM_DISARM and item.param1 not in (0.0, 1.0):
        return m.MAV_MISSION_INVALID_PARAM1
    elif item.command == m.MAV_CMD_DO_SET_ACTUATOR:
        if item.frame != m.MAV_FRAME_MISSION:
            return m.MAV_MISSION_UNSUPPORTED_FRAME
        return actuator_set_result(_params(item), int_xy=True)
    elif item.command == m.MAV_CMD_DO_JUMP:
        if not (math.isfinite(item.param1) and item.param1 >= 0 and item.param1 == int(item.param1)):
            return m.MAV_MISSION_INVALID_PARAM1
        if not (math.isfinite(item.param2) and 0 <= item.param2 <= MAX_JUMP_REPEAT):
            return m.MAV_MISSION_INVALID_PARAM2
    return m.MAV_MISSION_ACCEPTED


def _params(item: MissionItem) -> tuple[float, ...]:
    return (item.param1, item.param2, item.param3, item.param4, float(item.x), float(item.y), item.z)


def land_start_index(items: list[MissionItem]) -> int | None:
    """The seq of the DO_LAND_START marker DO_LAND_START flies from, or None (PX4
    PlannedMissionInterface::findLandStartItem: the last marker before the first LAND, searched from item 1)."""
    found = None
    for it in items[1:]:
        if it.command == m.MAV_CMD_DO_LAND_START:
            found = it.seq
        if it.command == m.MAV_CMD_NAV_LAND:
            break
    return found


def validate_sequence(items: list[MissionItem]) -> tuple[int, str]:
    """MAV_MISSION_RESULT for a whole mission and why: nothing may follow a LAND item (it ends on the ground)."""
    for it in items[:-1]:
        if it.command == m.MAV_CMD_NAV_LAND:
            return m.MAV_MISSION_INVALID, f"item {it.seq} LAND must be the last item"
    starts = [it for it in items if it.command == m.MAV_CMD_DO_LAND_START]
    if len(starts) > 1:  # PX4 FeasibilityChecker::checkLandPatternValidity
        return m.MAV_MISSION_INVALID, "more than one land start"
    if starts and not any(it.command == m.MAV_CMD_NAV_LAND and it.seq > starts[0].seq for it in items):
        return m.MAV_MISSION_INVALID, f"item {starts[0].seq} land start without a landing"
    for it in items:  # PX4 refuses a jump to nowhere (or to itself) when the mission is checked
        if it.command == m.MAV_CMD_DO_JUMP and (int(it.param1) >= len(items) or int(it.param1) == it.seq):
            return m.MAV_MISSION_INVALID, f"item {it.seq} DO_JUMP to item {int(it.param1)}"
    return m.MAV_MISSION_ACCEPTED, ""

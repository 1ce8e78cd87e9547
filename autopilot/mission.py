"""Mission items (autopilot/common/mission.py) converted into guidance waypoints in the local NED frame."""

from __future__ import annotations

import math
from dataclasses import replace

from autopilot.common.geo import GeoPoint, geodetic_to_ned
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.mission import (
    FORCE_MAGIC,
    PAYLOAD_COMMANDS,
    RELATIVE_FRAMES,
    MissionItem,
    actuator_set_values,
    float_xy,
)
from autopilot.control.guidance import (
    ACTION,
    DISARM,
    FORCE_DISARM,
    INTERNAL_SEQ,
    JUMP,
    LAND,
    ROI,
    ROI_NONE,
    RTL,
    SET_ACTUATOR,
    TAKEOFF,
    WAYPOINT,
    Waypoint,
)

DEFAULT_ACCEPTANCE_RADIUS = 0.5  # m (IMAV-M's)


def _ned(item: MissionItem, home: GeoPoint, prev: tuple[float, float, float]) -> tuple[float, float, float]:
    if item.frame == m.MAV_FRAME_LOCAL_NED:
        n, e = float_xy(item)
        return (n, e, item.z)
    lat, lon = float_xy(item)
    if item.x == 0 and item.y == 0:  # "here": PX4 keeps the current position for 0/0
        n, e = prev[0], prev[1]
    else:
        n, e, _ = geodetic_to_ned(home, GeoPoint(lat, lon, home.alt))
    down = -item.z if item.frame in RELATIVE_FRAMES else home.alt - item.z
    return (n, e, down)


def to_waypoints(
    items: list[MissionItem],
    home: GeoPoint,
    start: tuple[float, float, float],
    radius: float = DEFAULT_ACCEPTANCE_RADIUS,
) -> tuple[Waypoint, ...]:
    """Guidance waypoints for a validated mission; ``start`` is where a 0/0 position means "here"; ``radius`` the
    acceptance radius of items that give none (PX4: NAV_ACC_RAD)."""
    out: list[Waypoint] = []
    first: dict[int, int] = {}  # item seq → index of its first waypoint (DO_JUMP targets)
    prev = start
    for it in items:
        first[it.seq] = len(out)
        yaw = math.radians(it.param4) if math.isfinite(it.param4) else math.nan
        if it.command == m.MAV_CMD_NAV_WAYPOINT:
            pos = _ned(it, home, prev)
            r = it.param2 if math.isfinite(it.param2) and it.param2 > 0 else radius
            hold = it.param1 if math.isfinite(it.param1) else 0.0
            out.append(Waypoint(pos, yaw, r, 5.0, hold, WAYPOINT, it.seq))
            prev = pos
        elif it.command == m.MAV_CMD_NAV_TAKEOFF:
            pos = _ned(it, home, prev)
            pos = (prev[0], prev[1], pos[2])  # PX4 climbs over the current position
            out.append(Waypoint(pos, math.nan, radius, 5.0, 0.0, WAYPOINT, it.seq, action=TAKEOFF))
            prev = pos
        elif it.command == m.MAV_CMD_NAV_LOITER_TIME:
            pos = _ned(it, home, prev)
            hold = it.param1 if math.isfinite(it.param1) else 0.0
            out.append(Waypoint(pos, math.nan, radius, 5.0, hold, WAYPOINT, it.seq))
            prev = pos
        elif it.command == m.MAV_CMD_NAV_LAND:
            pos = _ned(it, home, prev) if math.isfinite(it.z) else prev
            over = (pos[0], pos[1], prev[2])  # fly over the landing point first (PX4 does), then descend
            out.append(Waypoint(over, math.nan, radius, 5.0, 0.0, WAYPOINT, INTERNAL_SEQ))
            out.append(Waypoint(over, yaw, DEFAULT_ACCEPTANCE_RADIUS, 5.0, 0.0, LAND, it.seq))
        elif it.command == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            out.append(Waypoint(prev, math.nan, DEFAULT_ACCEPTANCE_RADIUS, 5.0, 0.0, RTL, it.seq))
        elif it.command == m.MAV_CMD_NAV_LOITER_UNLIM:  # held until the mission is moved on (PX4: never reached)
            pos = _ned(it, home, prev)
            out.append(Waypoint(pos, yaw, radius, 5.0, math.inf, WAYPOINT, it.seq))
            prev = pos
        elif it.command == m.MAV_CMD_NAV_DELAY:  # PX4: reached at once where the vehicle is, then waits param1 s
            out.append(Waypoint(prev, math.nan, math.inf, 5.0, it.param1, WAYPOINT, it.seq))
        elif it.command == m.MAV_CMD_DO_JUMP:  # targets resolved below, once every item has its index
            out.append(
                Waypoint(
                    prev,
                    math.nan,
                    DEFAULT_ACCEPTANCE_RADIUS,
                    5.0,
                    0.0,
                    JUMP,
                    it.seq,
                    jump_to=int(it.param1),
                    repeat=int(it.param2),
                )
            )
        elif it.command == m.MAV_CMD_DO_CHANGE_SPEED:  # a new speed limit from here on (-1/-2: unchanged)
            speed = it.param2 if math.isfinite(it.param2) and it.param2 > 0 else math.nan
            out.append(Waypoint(prev, math.nan, DEFAULT_ACCEPTANCE_RADIUS, 5.0, 0.0, ACTION, it.seq, speed))
        else:
            out.append(_action(it, home, prev))
    return tuple(replace(w, jump_to=first[w.jump_to]) if w.kind == JUMP else w for w in out)


def _action(it: MissionItem, home: GeoPoint, prev: tuple[float, float, float]) -> Waypoint:
    """An item passed at once (PX4 sequences it and goes on): region of interest, VTOL transition, payload,
    actuators, arming."""
    action, roi, note = "", None, ""
    actuators: tuple[float, ...] = ()
    if it.command == m.MAV_CMD_DO_SET_ROI_LOCATION:  # a multicopter faces it (NaN-yaw items) until ROI_NONE
        action, roi = ROI, _ned(it, home, prev)
    elif it.command == m.MAV_CMD_DO_SET_ROI_NONE:
        action = ROI_NONE
    elif it.command == m.MAV_CMD_DO_LAND_START:  # only a marker (PX4 MissionBlock::issue_command)
        pass
    elif it.command == m.MAV_CMD_DO_SET_ACTUATOR:
        params = (it.param1, it.param2, it.param3, it.param4, float(it.x), float(it.y))
        action, actuators = SET_ACTUATOR, actuator_set_values(params, int_xy=True)
    elif it.command == m.MAV_CMD_COMPONENT_ARM_DISARM:
        # a mission is flown armed, so arming changes nothing; a disarm is the commander's (refused in the air
        # unless forced with param2 21196, as PX4's commander refuses it)
        if it.param1 == 0.0:
            action = FORCE_DISARM if it.param2 == FORCE_MAGIC else DISARM
    elif it.command == m.MAV_CMD_DO_VTOL_TRANSITION:  # PX4 passes it on a vehicle that is not a VTOL
        note = f"item {it.seq}: not a VTOL, transition skipped"
    else:
        note = f"item {it.seq}: no payload, {PAYLOAD_COMMANDS[it.command]} skipped"
    return Waypoint(
        prev,
        math.nan,
        DEFAULT_ACCEPTANCE_RADIUS,
        5.0,
        0.0,
        ACTION,
        it.seq,
        action=action,
        roi=roi,
        note=note[:50],
        actuators=actuators,
    )

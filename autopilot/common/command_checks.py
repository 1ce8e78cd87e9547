"""Which parameter slots of a MAV_CMD the vehicle uses, and the first slot that carries a value it would ignore.

PX4 refuses a command or a mission item that sets a parameter it does not use for that MAV_CMD (a COMMAND_ACK
DENIED, a MISSION_ACK MAV_MISSION_INVALID_PARAMn), rather than ignoring the value: a client that sends one
believes it asked for something the vehicle will not do. A slot is "not set" when it holds 0 or NaN, or, for
the int32 x/y of MISSION_ITEM_INT and COMMAND_INT, 0 or INT32_MAX.

Slots 5-7 of a mission item are only checked in MAV_FRAME_MISSION, where x/y/z are plain parameters; in a global
or local frame they are the item's position (a NAV_RTL item carrying a position is accepted, as in PX4).

Only the commands listed in :data:`USED` are checked, with the masks PX4 applies to them; every other command
keeps its own handling (a mask guessed from the MAVLink definition alone could refuse what PX4 accepts).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from autopilot.common.mavlink_dialect import common as m

INT32_MAX = 2**31 - 1  # MISSION_ITEM_INT / COMMAND_INT x/y "not set"


@dataclass(frozen=True)
class Used:
    """Bit n-1 of ``p1_4`` set: param n (1-4) is used; bit 0/1/2 of ``p5_7``: param 5/6/7 (x/y/z)."""

    p1_4: int
    p5_7: int


USED: dict[int, Used] = {
    m.MAV_CMD_NAV_WAYPOINT: Used(0x0B, 0x07),  # hold, acceptance radius, yaw; no pass radius (param3)
    m.MAV_CMD_NAV_TAKEOFF: Used(0x08, 0x07),  # yaw only (pitch and the empty slots are not used by a multicopter)
    m.MAV_CMD_NAV_RETURN_TO_LAUNCH: Used(0x00, 0x00),
    m.MAV_CMD_NAV_DELAY: Used(0x0F, 0x00),  # delay s, or hour/minute/second
    m.MAV_CMD_COMPONENT_ARM_DISARM: Used(0x03, 0x00),  # arm, force
}
# Checked as commands too (COMMAND_LONG / COMMAND_INT, answered DENIED). Take-off is not: ground stations send
# MAV_CMD_NAV_TAKEOFF commands with a pitch in param1 (QGC: -1), which a multicopter ignores.
COMMANDS_CHECKED = frozenset((m.MAV_CMD_NAV_WAYPOINT, m.MAV_CMD_NAV_RETURN_TO_LAUNCH, m.MAV_CMD_COMPONENT_ARM_DISARM))


def _unset(value: float) -> bool:
    return value == 0 or math.isnan(value)


def _unset_int(value: int) -> bool:
    return value in (0, INT32_MAX)


def first_unused_set(
    command: int, p1_4: Sequence[float], p5_7: Sequence[float] | None = None, int_xy: bool = False
) -> int:
    """The number (1-7) of the first slot ``command`` does not use that carries a value, else 0. ``p5_7`` None:
    slots 5-7 are not checked; ``int_xy``: slots 5 and 6 are int32 (MISSION_ITEM_INT, COMMAND_INT)."""
    used = USED.get(command)
    if used is None:
        return 0
    for i, v in enumerate(p1_4[:4]):
        if not used.p1_4 & (1 << i) and not _unset(v):
            return i + 1
    if p5_7 is not None:
        for i, v in enumerate(p5_7[:3]):
            if used.p5_7 & (1 << i):
                continue
            if not (_unset_int(int(v)) if int_xy and i < 2 else _unset(v)):
                return i + 5
    return 0


def command_unused_param(command: int, params: Sequence[float], int_xy: bool = False) -> int:
    """For a COMMAND_LONG (7 floats) or COMMAND_INT (p1-p4, x, y, z with ``int_xy``): the first set slot the
    command does not use, 0 if none or the command is not checked as a command. Answer: MAV_RESULT_DENIED."""
    if command not in COMMANDS_CHECKED:
        return 0
    return first_unused_set(command, params[:4], params[4:7], int_xy)


_INVALID_PARAM = (
    m.MAV_MISSION_INVALID_PARAM1,
    m.MAV_MISSION_INVALID_PARAM2,
    m.MAV_MISSION_INVALID_PARAM3,
    m.MAV_MISSION_INVALID_PARAM4,
    m.MAV_MISSION_INVALID_PARAM5_X,
    m.MAV_MISSION_INVALID_PARAM6_Y,
    m.MAV_MISSION_INVALID_PARAM7,
)


def invalid_param_result(slot: int) -> int:
    """MAV_MISSION_INVALID_PARAMn for slot n (1-7)."""
    return _INVALID_PARAM[slot - 1]

"""Flight modes and their PX4 encoding (docs/px4-compatibility.md §1.4), the one place that maps one to the other.

PX4's ``custom_mode`` is ``(main_mode << 16) | (sub_mode << 24)``; MAVSDK, pymavlink/MAVProxy and QGC decode it
so only when the heartbeat says autopilot = PX4 and ``base_mode`` has CUSTOM_MODE_ENABLED.
"""

from __future__ import annotations

import enum

# PX4 main modes and AUTO sub-modes
MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO, MAIN_ACRO, MAIN_OFFBOARD, MAIN_STABILIZED = 1, 2, 3, 4, 5, 6, 7
AUTO_READY, AUTO_TAKEOFF, AUTO_LOITER, AUTO_MISSION, AUTO_RTL, AUTO_LAND = 1, 2, 3, 4, 5, 6


class Mode(enum.Enum):
    HOLD = (MAIN_AUTO, AUTO_LOITER)
    TAKEOFF = (MAIN_AUTO, AUTO_TAKEOFF)
    MISSION = (MAIN_AUTO, AUTO_MISSION)
    RTL = (MAIN_AUTO, AUTO_RTL)
    LAND = (MAIN_AUTO, AUTO_LAND)
    OFFBOARD = (MAIN_OFFBOARD, 0)
    POSCTL = (MAIN_POSCTL, 0)  # position mode flown with MANUAL_CONTROL sticks
    ALTCTL = (MAIN_ALTCTL, 0)  # altitude mode: sticks tilt, the altitude holds

    @property
    def manual(self) -> bool:
        """Flown with manual control input (PX4's mode_req_manual_control)."""
        return self in (Mode.POSCTL, Mode.ALTCTL)

    @property
    def custom_mode(self) -> int:
        main, sub = self.value
        return (main << 16) | (sub << 24)

    @classmethod
    def from_px4(cls, main: int, sub: int) -> Mode | None:
        """The mode for a DO_SET_MODE (main, sub) pair; None if this vehicle does not fly it."""
        for m in cls:
            if m.value == (main, sub) or (main == MAIN_OFFBOARD and m is cls.OFFBOARD):
                return m
        return None

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> Mode | None:
        return cls.from_px4((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE values, as EXTENDED_SYS_STATE reports them."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


_MAIN_NAMES = {v: k.removeprefix("MAIN_") for k, v in list(globals().items()) if k.startswith("MAIN_")}
_AUTO_NAMES = {v: k.removeprefix("AUTO_") for k, v in list(globals().items()) if k.startswith("AUTO_")}


def px4_mode_name(custom_mode: int) -> str | None:
    """The name of a PX4 ``custom_mode``: this vehicle's :class:`Mode`, else PX4's main (and AUTO sub) mode name."""
    mode = Mode.from_custom_mode(custom_mode)
    if mode is not None:
        return mode.name
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    if main not in _MAIN_NAMES:
        return None
    name = _MAIN_NAMES[main]
    if main == MAIN_AUTO and sub:
        name += "." + _AUTO_NAMES.get(sub, str(sub))
    return name

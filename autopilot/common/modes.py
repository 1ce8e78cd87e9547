"""Flight modes and their PX4 encoding (docs/px4-compatibility.md §1.4), the one place that maps one to the other.

PX4's ``custom_mode`` is ``(main_mode << 16) | (sub_mode << 24)``; MAVSDK, pymavlink/MAVProxy and QGC decode it
so only when the heartbeat says autopilot = PX4 and ``base_mode`` has CUSTOM_MODE_ENABLED.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

# PX4 main modes and AUTO sub-modes (PX4 commander/px4_custom_mode.h)
MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO, MAIN_ACRO, MAIN_OFFBOARD, MAIN_STABILIZED = 1, 2, 3, 4, 5, 6, 7
MAIN_TERMINATION = 10
AUTO_READY, AUTO_TAKEOFF, AUTO_LOITER, AUTO_MISSION, AUTO_RTL, AUTO_LAND = 1, 2, 3, 4, 5, 6
AUTO_FOLLOW_TARGET, AUTO_PRECLAND = 8, 9
POSCTL_POSCTL, POSCTL_ORBIT, POSCTL_SLOW = 0, 1, 2  # POSCTL sub-modes


class Mode(enum.Enum):
    HOLD = (MAIN_AUTO, AUTO_LOITER)
    TAKEOFF = (MAIN_AUTO, AUTO_TAKEOFF)
    MISSION = (MAIN_AUTO, AUTO_MISSION)
    RTL = (MAIN_AUTO, AUTO_RTL)
    LAND = (MAIN_AUTO, AUTO_LAND)
    OFFBOARD = (MAIN_OFFBOARD, 0)
    ORBIT = (MAIN_POSCTL, POSCTL_ORBIT)
    FOLLOW_TARGET = (MAIN_AUTO, AUTO_FOLLOW_TARGET)
    POSCTL = (MAIN_POSCTL, 0)  # position mode flown with MANUAL_CONTROL sticks
    ALTCTL = (MAIN_ALTCTL, 0)  # altitude mode: sticks tilt, the altitude holds
    STABILIZED = (MAIN_STABILIZED, 0)  # the sticks set the attitude and the collective
    MANUAL = (MAIN_MANUAL, 0)  # a PX4 multicopter flies MANUAL as STABILIZED
    ACRO = (MAIN_ACRO, 0)  # the sticks set the body rates and the collective

    @property
    def custom_mode(self) -> int:
        main, sub = self.value
        return (main << 16) | (sub << 24)

    @property
    def px4(self) -> Px4Mode:
        """PX4's description of this mode (its name, standard mode, UI class): :data:`PX4_MODES`."""
        return PX4_MODES[self.value]

    @property
    def standard_mode(self) -> StandardMode:
        return self.px4.standard

    @classmethod
    def from_standard_mode(cls, standard: int) -> Mode | None:
        """The mode a DO_SET_STANDARD_MODE selects; None for NON_STANDARD and for standard modes this vehicle lacks."""
        if standard == StandardMode.NON_STANDARD:
            return None
        return next((m for m in cls if m.standard_mode == standard), None)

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


class StandardMode(enum.IntEnum):
    """MAVLink's MAV_STANDARD_MODE (PX4 lib/modes/standard_modes.hpp ``StandardMode``)."""

    NON_STANDARD = 0
    POSITION_HOLD = 1
    ORBIT = 2
    CRUISE = 3
    ALTITUDE_HOLD = 4
    SAFE_RECOVERY = 5
    MISSION = 6
    LAND = 7
    TAKEOFF = 8


@dataclass(frozen=True)
class Px4Mode:
    """One PX4 flight mode as the standard-modes protocol presents it (docs/px4-compatibility.md §1.6)."""

    nav_state: int  # PX4's vehicle_status NAVIGATION_STATE_*: AVAILABLE_MODES lists modes in this order
    name: str  # PX4's mode_util::nav_state_names (lib/modes/ui.hpp)
    standard: StandardMode  # mode_util::getStandardModeFromNavState for a multicopter that is not a VTOL
    advanced: bool  # mode_util::isAdvanced: everything but Altitude, Position and external modes
    user_selectable: bool = True  # PX4's can_set_nav_states_mask (ModeManagement::getModeStatus): all but Termination


_S = StandardMode
# Every PX4 multicopter mode that has a custom_mode of its own, keyed by (main, sub) as Mode's values are. A Mode
# added to the enum takes its name and standard mode from here (a unit test checks that each one has an entry).
# Descend (nav_state 12) shares AUTO.LAND's custom_mode and VTOL Takeoff does not apply to a multicopter.
PX4_MODES: dict[tuple[int, int], Px4Mode] = {
    (MAIN_MANUAL, 0): Px4Mode(0, "Manual", _S.NON_STANDARD, True),
    (MAIN_ALTCTL, 0): Px4Mode(1, "Altitude", _S.ALTITUDE_HOLD, False),
    (MAIN_POSCTL, POSCTL_POSCTL): Px4Mode(2, "Position", _S.POSITION_HOLD, False),
    (MAIN_AUTO, AUTO_MISSION): Px4Mode(3, "Mission", _S.MISSION, True),
    (MAIN_AUTO, AUTO_LOITER): Px4Mode(4, "Hold", _S.NON_STANDARD, True),
    (MAIN_AUTO, AUTO_RTL): Px4Mode(5, "Return", _S.SAFE_RECOVERY, True),
    (MAIN_POSCTL, POSCTL_SLOW): Px4Mode(6, "Position Slow", _S.NON_STANDARD, True),
    (MAIN_ACRO, 0): Px4Mode(10, "Acro", _S.NON_STANDARD, True),
    (MAIN_TERMINATION, 0): Px4Mode(13, "Termination", _S.NON_STANDARD, True, False),
    (MAIN_OFFBOARD, 0): Px4Mode(14, "Offboard", _S.NON_STANDARD, True),
    (MAIN_STABILIZED, 0): Px4Mode(15, "Stabilized", _S.NON_STANDARD, True),
    (MAIN_AUTO, AUTO_TAKEOFF): Px4Mode(17, "Takeoff", _S.TAKEOFF, True),
    (MAIN_AUTO, AUTO_LAND): Px4Mode(18, "Land", _S.LAND, True),
    (MAIN_AUTO, AUTO_FOLLOW_TARGET): Px4Mode(19, "Follow Target", _S.NON_STANDARD, True),
    (MAIN_AUTO, AUTO_PRECLAND): Px4Mode(20, "Precision Landing", _S.NON_STANDARD, True),
    (MAIN_POSCTL, POSCTL_ORBIT): Px4Mode(21, "Orbit", _S.ORBIT, True),
}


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

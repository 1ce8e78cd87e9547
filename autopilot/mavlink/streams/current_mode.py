"""CURRENT_MODE (436): the standard mode and PX4 custom mode flown (PX4's CURRENT_MODE.hpp), 0.5 Hz on every link
(PX4 configures it so in its NORMAL and ONBOARD sets) and on every mode change (the standard-modes service).

``intended_custom_mode`` is PX4's ``nav_state_user_intention``: the mode the user chose, which differs from the one
flown while a PX4 failsafe holds it. This vehicle's failsafes switch the mode itself (docs/px4-compatibility.md §9),
so the two are always the same.
"""

from autopilot.common.modes import Mode
from autopilot.mavlink import dialect
from autopilot.mavlink.streams.stream import Stream


def send_mode(mav, mode: Mode) -> None:
    dialect.send_current_mode(mav, int(mode.standard_mode), mode.custom_mode, mode.custom_mode)


def send(mav, t) -> bool:
    send_mode(mav, t.mode)
    return True


STREAM = Stream("CURRENT_MODE", dialect.MAVLINK_MSG_ID_CURRENT_MODE, 0.5, 0.5, send)

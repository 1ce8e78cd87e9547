"""The MAVLink messages this vehicle sends beyond pymavlink's ``common`` dialect (docs/px4-compatibility.md §1.6).

AVAILABLE_MODES (435), CURRENT_MODE (436) and AVAILABLE_MODES_MONITOR (437) are not in pymavlink 2.4.50's
``common`` dialect, only in ``development`` (and ``all``). The services use common's constants, and a link's encoder
is whatever mavutil's dialect is (``all`` by default at 2.4.50, ``MAVLINK_DIALECT`` can make it anything), so these
three are built from the ``development`` dialect's generated classes, which carry the standard definitions' field
order and CRC extras, and sent with the link encoder's ``send``: it packs any message object with that object's CRC
extra and the link's sequence number, ids and signing. They go out byte for byte the same whatever the links'
dialect. Nothing received needs them: DO_SET_STANDARD_MODE arrives as COMMAND_LONG/COMMAND_INT and AVAILABLE_MODES
is asked for with REQUEST_MESSAGE.
"""

from __future__ import annotations

from typing import Any

from autopilot.common.mavlink_dialect import development as dev

MAVLINK_MSG_ID_AVAILABLE_MODES: int = dev.MAVLINK_MSG_ID_AVAILABLE_MODES
MAVLINK_MSG_ID_CURRENT_MODE: int = dev.MAVLINK_MSG_ID_CURRENT_MODE
MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR: int = dev.MAVLINK_MSG_ID_AVAILABLE_MODES_MONITOR
MAV_MODE_PROPERTY_ADVANCED: int = dev.MAV_MODE_PROPERTY_ADVANCED
MAV_MODE_PROPERTY_NOT_USER_SELECTABLE: int = dev.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
MODE_NAME_LEN = 35  # AVAILABLE_MODES.mode_name, char[35]


def send_available_modes(
    mav: Any, count: int, index: int, standard: int, custom_mode: int, properties: int, name: str
) -> None:
    """One AVAILABLE_MODES; ``name`` is cut to the field (MAVLink leaves it unterminated at full length)."""
    encoded = name.encode()[:MODE_NAME_LEN]
    mav.send(dev.MAVLink_available_modes_message(count, index, standard, custom_mode, properties, encoded))


def send_current_mode(mav: Any, standard: int, custom_mode: int, intended_custom_mode: int) -> None:
    mav.send(dev.MAVLink_current_mode_message(standard, custom_mode, intended_custom_mode))


def send_available_modes_monitor(mav: Any, seq: int) -> None:
    mav.send(dev.MAVLink_available_modes_monitor_message(seq & 0xFF))

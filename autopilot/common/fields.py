"""MAVLink field encodings that the vehicle and the ground station both need, defined once.

- ``char[]`` fields (param_id, STATUSTEXT text, DEBUG_VECT name): pymavlink hands them over as str or bytes
  depending on its version, and a NUL ends the text.
- Integer parameters travel byte-wise in PARAM_VALUE/PARAM_SET's float field (PARAM_ENCODE_BYTEWISE, PX4).
"""

from __future__ import annotations

import struct

from autopilot.common.mavlink_dialect import common as m

INT_PARAM_TYPES = frozenset(
    {
        m.MAV_PARAM_TYPE_INT32,
        m.MAV_PARAM_TYPE_UINT32,
        m.MAV_PARAM_TYPE_INT16,
        m.MAV_PARAM_TYPE_UINT16,
        m.MAV_PARAM_TYPE_INT8,
        m.MAV_PARAM_TYPE_UINT8,
    }
)


def text(raw: str | bytes | bytearray) -> str:
    """A char[] field as str, up to its first NUL."""
    if isinstance(raw, (bytes, bytearray)):
        raw = bytes(raw).decode("utf-8", "replace")
    return str(raw).split("\x00", 1)[0]


def param_to_wire(is_int: bool, value: float) -> float:
    """The float that carries ``value`` in a PARAM_VALUE or PARAM_SET."""
    return struct.unpack("<f", struct.pack("<i", round(value)))[0] if is_int else value


def param_from_wire(param_type: int, raw: float) -> float:
    """The value a PARAM_VALUE or PARAM_SET carries in its float field."""
    if param_type in INT_PARAM_TYPES:
        return float(struct.unpack("<i", struct.pack("<f", raw))[0])
    return raw

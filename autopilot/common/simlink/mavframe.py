"""MAVLink 2 framing for the simulator link, fast enough for the lockstep loop.

pymavlink's generated dialect is the definition of every message (id, field order, struct layout, CRC extra);
this module only frames its payloads without building pymavlink message objects, which costs about 16 µs per
message where this costs 2–3. Frames are standard MAVLink 2 (unsigned), byte-identical to pymavlink's output; a
property test checks both directions.
"""

from __future__ import annotations

import re
import struct
from typing import Any

from fastcrc.crc16 import mcrf4xx

from autopilot.common.mavlink_dialect import common as mavlink

STX = 0xFD
HEADER = struct.Struct("<BBBBBBBHB")  # stx, len, incompat, compat, seq, sysid, compid, msgid (24 bit split)
HEADER_LEN = 10


class FrameError(ValueError):
    """A frame that is not a well-formed, known MAVLink 2 message."""


class MessageLayout:
    """Wire layout of one MAVLink message type, taken from pymavlink's generated class."""

    def __init__(self, cls: Any) -> None:  # a pymavlink generated message class (untyped)
        self.cls = cls
        self.msgid: int = cls.id
        self.name: str = cls.msgname
        self.crc_extra: int = cls.crc_extra
        self.struct: struct.Struct = cls.unpacker
        self.size: int = cls.unpacker.size
        self.fieldnames: list[str] = list(cls.ordered_fieldnames)
        self._crc_byte = bytes([self.crc_extra])

    def frame(self, payload_values: tuple, seq: int, sysid: int, compid: int) -> bytes:
        """A frame whose payload is ``struct.pack`` of the flattened values in wire (ordered_fieldnames) order."""
        payload = self.struct.pack(*payload_values).rstrip(b"\0") or b"\0"  # MAVLink 2 drops trailing zeros
        msgid = self.msgid
        head = HEADER.pack(STX, len(payload), 0, 0, seq & 0xFF, sysid, compid, msgid & 0xFFFF, msgid >> 16)
        body = head + payload
        crc = mcrf4xx(self._crc_byte, mcrf4xx(body[1:], 0xFFFF))
        return body + crc.to_bytes(2, "little")

    def head(self, n: int) -> struct.Struct:
        """The struct of the payload's first ``n`` flat values (an array may be cut short, a string may not): the
        same codes, so packing and unpacking them changes those values exactly as the whole payload's would."""
        codes, left = [], n
        for count, code in re.findall(r"(\d*)([a-zA-Z?])", self.struct.format.lstrip("<")):
            if left == 0:
                break
            k = int(count or 1)
            if code in "sp":  # one value however long
                codes.append(f"{count}{code}")
                left -= 1
            else:
                codes.append(f"{min(k, left)}{code}")
                left -= min(k, left)
        if left:
            raise ValueError(f"{self.name} has fewer than {n} values")
        return struct.Struct("<" + "".join(codes))

    def values(self, payload: bytes) -> tuple:
        if len(payload) < self.size:
            payload = payload + bytes(self.size - len(payload))
        return self.struct.unpack_from(payload)


def split(frame: bytes, layouts: dict[int, MessageLayout]) -> tuple[MessageLayout, tuple, int, int]:
    """Check one frame and return (layout, flat values, sysid, compid). Raises FrameError on anything malformed."""
    if len(frame) < HEADER_LEN + 2 or frame[0] != STX:
        raise FrameError("not a MAVLink 2 frame")
    _, n, incompat, _, _, sysid, compid, lo, hi = HEADER.unpack_from(frame)
    if incompat & ~0x01:
        raise FrameError(f"unsupported incompat flags {incompat:#x}")
    signed = 13 if incompat & 0x01 else 0
    if len(frame) != HEADER_LEN + n + 2 + signed:
        raise FrameError(f"frame length {len(frame)} does not match payload length {n}")
    msgid = lo | (hi << 16)
    layout = layouts.get(msgid)
    if layout is None:
        raise FrameError(f"unexpected message id {msgid}")
    end = HEADER_LEN + n
    crc = mcrf4xx(layout._crc_byte, mcrf4xx(frame[1:end], 0xFFFF))
    if crc != int.from_bytes(frame[end : end + 2], "little"):
        raise FrameError(f"bad CRC on {layout.name}")
    if n > layout.size:
        raise FrameError(f"{layout.name} payload of {n} bytes exceeds {layout.size}")
    return layout, layout.values(frame[HEADER_LEN:end]), sysid, compid


__all__ = ["FrameError", "MessageLayout", "mavlink", "split"]

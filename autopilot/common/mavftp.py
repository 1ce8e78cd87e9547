"""MAVLink FTP's payload (FILE_TRANSFER_PROTOCOL.payload, mavlink.io/en/services/ftp.html): header, opcodes and
NAK error codes, shared by the vehicle's server and the ground station's client.

Header (12 bytes, little-endian): ``uint16 seq_number | uint8 session | uint8 opcode | uint8 size |
uint8 req_opcode | uint8 burst_complete | uint8 padding | uint32 offset``, then up to 239 data bytes.
"""

from __future__ import annotations

import enum
import struct
from typing import NamedTuple

PAYLOAD = 251
DATA_MAX = 239
_HEADER = struct.Struct("<HBBBBBBI")


class Op(enum.IntEnum):
    NONE = 0
    TERMINATE_SESSION = 1
    RESET_SESSIONS = 2
    LIST_DIRECTORY = 3
    OPEN_FILE_RO = 4
    READ_FILE = 5
    CREATE_FILE = 6
    WRITE_FILE = 7
    REMOVE_FILE = 8
    CREATE_DIRECTORY = 9
    REMOVE_DIRECTORY = 10
    OPEN_FILE_WO = 11
    TRUNCATE_FILE = 12
    RENAME = 13
    CALC_FILE_CRC32 = 14
    BURST_READ_FILE = 15
    ACK = 128
    NAK = 129


class Err(enum.IntEnum):
    NONE = 0
    FAIL = 1
    FAIL_ERRNO = 2  # data[1]: the errno
    INVALID_DATA_SIZE = 3
    INVALID_SESSION = 4
    NO_SESSIONS_AVAILABLE = 5
    EOF = 6
    UNKNOWN_COMMAND = 7
    FILE_EXISTS = 8
    FILE_PROTECTED = 9
    FILE_NOT_FOUND = 10


class Payload(NamedTuple):
    seq: int
    session: int
    opcode: int
    size: int
    req_opcode: int
    burst_complete: int
    offset: int
    data: bytes

    def pack(self) -> bytes:
        head = _HEADER.pack(
            self.seq & 0xFFFF,
            self.session,
            self.opcode,
            self.size,
            self.req_opcode,
            self.burst_complete,
            0,
            self.offset,
        )
        return (head + self.data[:DATA_MAX]).ljust(PAYLOAD, b"\0")

    @classmethod
    def unpack(cls, raw: bytes | list[int]) -> Payload:
        b = bytes(raw).ljust(PAYLOAD, b"\0")
        seq, session, opcode, size, req, burst, _pad, offset = _HEADER.unpack_from(b, 0)
        return cls(seq, session, opcode, size, req, burst, offset, b[12 : 12 + min(size, DATA_MAX)])

    def text(self) -> str:
        """The data as a path: up to its first NUL."""
        return self.data.split(b"\0", 1)[0].decode("utf-8", "replace")


def request(
    seq: int, opcode: Op, session: int = 0, offset: int = 0, data: bytes = b"", size: int | None = None
) -> Payload:
    return Payload(seq, session, opcode, len(data) if size is None else size, 0, 0, offset, data)

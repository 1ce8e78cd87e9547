"""Client side of MAVLink FTP (autopilot/common/mavftp.py): list a folder, get and put a file, one request at a
time, each re-sent unchanged on timeout. NAKs become FtpClientError with the protocol's error name."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

from autopilot.common.mavftp import DATA_MAX, Err, Op, Payload, request
from gcs.link import Vehicle

TIMEOUT = 0.5
RETRIES = 5


class FtpClientError(RuntimeError):
    pass


class DirEntry(NamedTuple):
    name: str
    is_dir: bool
    size: int


class FtpClient:
    def __init__(self, v: Vehicle) -> None:
        self.v = v
        self.seq = 0

    def _ask(self, op: Op, data: bytes = b"", offset: int = 0, session: int = 0, eof_ok: bool = False) -> Payload:
        self.seq = (self.seq + 1) & 0xFFFF
        seq = self.seq
        frame = request(seq, op, session, offset, data).pack()
        for _ in range(RETRIES + 1):
            self.v.conn.mav.file_transfer_protocol_send(0, self.v.sysid, self.v.compid, frame)
            while True:
                msg = self.v.recv(["FILE_TRANSFER_PROTOCOL"], TIMEOUT)
                if msg is None:
                    break
                p = Payload.unpack(msg.payload)
                if p.seq != (seq + 1) & 0xFFFF or p.req_opcode != op:
                    continue  # an answer to an earlier try
                self.seq = p.seq
                if p.opcode == Op.NAK:
                    err = Err(p.data[0]) if p.data and p.data[0] in Err._value2member_map_ else Err.FAIL
                    if err == Err.EOF and eof_ok:
                        return p
                    detail = f" (errno {p.data[1]})" if err == Err.FAIL_ERRNO and len(p.data) > 1 else ""
                    raise FtpClientError(f"{op.name}: {err.name}{detail}")
                return p
        raise FtpClientError(f"{op.name}: no answer")

    def reset(self) -> None:
        self._ask(Op.RESET_SESSIONS)

    def list(self, path: str) -> list[DirEntry]:
        out: list[DirEntry] = []
        offset = 0
        while True:
            p = self._ask(Op.LIST_DIRECTORY, path.encode(), offset=offset, eof_ok=True)
            if p.opcode == Op.NAK:
                return out
            items = [x for x in p.data.split(b"\0") if x]
            if not items:
                return out
            for item in items:
                kind, rest = item[:1], item[1:].decode("utf-8", "replace")
                if kind == b"D":
                    out.append(DirEntry(rest, True, 0))
                elif kind == b"F":
                    name, _, size = rest.partition("\t")
                    out.append(DirEntry(name, False, int(size.split("\t")[0] or 0)))
            offset += len(items)

    def get(self, remote: str, local: str | os.PathLike, progress: Callable[[int, int], None] | None = None) -> int:
        p = self._ask(Op.OPEN_FILE_RO, remote.encode())
        session, size = p.session, int.from_bytes(p.data[:4], "little")
        data = bytearray()
        try:
            while len(data) < size:
                r = self._ask(Op.READ_FILE, offset=len(data), session=session, eof_ok=True)
                if r.opcode == Op.NAK or not r.data:
                    break
                data += r.data
                if progress:
                    progress(len(data), size)
        finally:
            self._ask(Op.TERMINATE_SESSION, session=session)
        if len(data) != size:
            raise FtpClientError(f"{remote}: {len(data)} of {size} bytes")
        Path(local).write_bytes(bytes(data))
        return size

    def put(self, local: str | os.PathLike, remote: str, progress: Callable[[int, int], None] | None = None) -> int:
        data = Path(local).read_bytes()
        p = self._ask(Op.CREATE_FILE, remote.encode())
        session = p.session
        try:
            for ofs in range(0, len(data), DATA_MAX):
                self._ask(Op.WRITE_FILE, data[ofs : ofs + DATA_MAX], offset=ofs, session=session)
                if progress:
                    progress(min(ofs + DATA_MAX, len(data)), len(data))
        finally:
            self._ask(Op.TERMINATE_SESSION, session=session)
        return len(data)

"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) as PX4's mavlink_ftp answers it, over a root folder of its own.

Each request is answered by one ACK or NAK (seq + 1, req_opcode the request's), except BurstReadFile, whose data
streams from ``poll`` in consecutive ACKs, the one reaching the end of the file marked burst_complete (a burst
from the end gets NAK EOF). One session per link, as PX4 (a second open gets NoSessionsAvailable); its id is the
one the opening request carried (PX4 always answers 0, which clients that number their sessions, pymavlink's
mavftp, race against). A session idle for STALE seconds gives way to a new open (a client that lost a
TerminateSession answer would otherwise be locked out). System
errors are NAK FailErrno with the errno in data[1], except a missing path (FileNotFound) and an existing one on
create (FileExists), as PX4 main reports them.

Paths are relative to the root ("/" is the root). One that leaves it (``..``, a symlink out, an absolute path
elsewhere) is refused with NAK FileProtected before anything is read or written.

``@PARAM/param.pck`` (``?withdefaults=1`` for the defaults too) is the parameter table packed as PX4 main serves it
(autopilot.common.param_pack), read-only through OpenFileRO; writing a param.pck to ``@PARAM/`` (CreateFile or
OpenFileWO, WriteFile, TerminateSession) sets the parameters it holds.
"""

from __future__ import annotations

import errno
import io
import logging
import os
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, Protocol

from autopilot.common.mavftp import DATA_MAX, Err, Op, Payload
from autopilot.mavlink.port import Handler, Port, Sender

log = logging.getLogger("autopilot.mavlink.ftp")

PARAM_DIR = "@PARAM"
PARAM_FILE = "param.pck"
BURST = 32  # burst packets per poll and link (~7.6 kB; polls ~5 ms apart)
STALE = 3.0  # s (wall) without a request after which an open session gives way to a new open


class ParamFiles(Protocol):
    """The parameter table as param.pck sees it."""

    def packed(self, with_defaults: bool) -> bytes: ...

    def load(self, data: bytes) -> list[str]:
        """Set the parameters of a packed file; the problems (each one parameter, or the file), empty if none."""
        ...


class _RefusedError(Exception):
    def __init__(self, err: Err, code: int = 0) -> None:
        self.err, self.code = err, code


@dataclass
class _Session:
    stream: BinaryIO
    size: int
    params_upload: bool = False  # written to @PARAM: the bytes set the parameters at the end of the session
    burst_offset: int | None = None  # a burst in progress: the next offset
    burst_seq: int = 0
    burst_session: int = 0
    target: tuple[int, int] = (0, 0)  # who asked for the burst (sysid, compid)
    id: int = 0  # the session id the opening request carried
    used: float = 0.0  # wall time of its last request


class FtpService:
    def __init__(self, root: Path, port: Port, params: ParamFiles | None = None) -> None:
        self.root = root.resolve()
        self.port = port
        self.params = params
        self._sessions: dict[int, tuple[Sender, _Session]] = {}
        self._asker = (0, 0)  # (sysid, compid) of the request being handled
        self._work: dict[Op, Callable[[Sender, Payload], Payload | None]] = {
            Op.NONE: lambda link, p: _ack(p),
            Op.TERMINATE_SESSION: self._terminate,
            Op.RESET_SESSIONS: self._reset,
            Op.LIST_DIRECTORY: self._list,
            Op.OPEN_FILE_RO: self._open_read,
            Op.READ_FILE: self._read,
            Op.CREATE_FILE: lambda link, p: self._open_write(link, p, create=True),
            Op.OPEN_FILE_WO: lambda link, p: self._open_write(link, p, create=False),
            Op.WRITE_FILE: self._write,
            Op.REMOVE_FILE: lambda link, p: self._on_path(p, os.unlink),
            Op.CREATE_DIRECTORY: lambda link, p: self._on_path(p, os.mkdir),
            Op.REMOVE_DIRECTORY: lambda link, p: self._on_path(p, os.rmdir),
            Op.TRUNCATE_FILE: lambda link, p: self._on_path(p, lambda path: os.truncate(path, p.offset)),
            Op.RENAME: self._rename,
            Op.CALC_FILE_CRC32: self._crc32,
            Op.BURST_READ_FILE: self._burst,
        }

    def handlers(self) -> dict[str, Handler]:
        return {"FILE_TRANSFER_PROTOCOL": self.handle}

    # --- dispatch ----------------------------------------------------------------------------------------------

    def handle(self, link: Sender, msg: Any) -> None:
        p = Payload.unpack(msg.payload)
        self._asker = (msg.get_srcSystem(), msg.get_srcComponent())
        work = self._work.get(Op(p.opcode)) if p.opcode in Op._value2member_map_ else None
        if p.size > DATA_MAX:
            reply: Payload | None = _nak(p, Err.INVALID_DATA_SIZE)
        elif work is None:
            reply = _nak(p, Err.UNKNOWN_COMMAND)
        else:
            try:
                reply = work(link, p)
            except _RefusedError as exc:
                reply = _nak(p, exc.err, exc.code)
            except OSError as exc:
                reply = _os_nak(p, exc)
        if reply is not None:
            log.debug(
                "FTP %s seq %d session %d offset %d size %d -> %s %s",
                _name(p.opcode),
                p.seq,
                p.session,
                p.offset,
                p.size,
                _name(reply.opcode),
                reply.data[:1].hex() if reply.opcode == Op.NAK else "",
            )
            _send(link, reply, self._asker)

    # --- paths -------------------------------------------------------------------------------------------------

    def _path(self, text: str) -> Path:
        """The real path of a request's path inside the root; refused if it is not inside."""
        real = (self.root / text.lstrip("/")).resolve()
        if real != self.root and self.root not in real.parents:
            log.warning("FTP: %r leaves the root, refused", text)
            raise _RefusedError(Err.FILE_PROTECTED)
        return real

    def _session(self, link: Sender, p: Payload) -> _Session:
        entry = self._sessions.get(id(link))
        if entry is None or p.session != entry[1].id:
            raise _RefusedError(Err.INVALID_SESSION)
        entry[1].used = self.port.now()
        return entry[1]

    def _new_session(self, link: Sender, session: _Session, p: Payload) -> Payload:
        old = self._sessions.get(id(link))
        if old is not None and self.port.now() - old[1].used < STALE:
            session.stream.close()
            raise _RefusedError(Err.NO_SESSIONS_AVAILABLE)
        if old is not None:  # a client that never terminated it (or lost the answer): it gives way
            log.info("FTP: session idle for %.1f s closed for a new open", self.port.now() - old[1].used)
            self._close(old[1])
        session.id, session.used = p.session, self.port.now()
        self._sessions[id(link)] = (link, session)
        return _ack(p, session.size.to_bytes(4, "little"))

    # --- operations --------------------------------------------------------------------------------------------

    def _terminate(self, link: Sender, p: Payload) -> Payload:
        s = self._session(link, p)
        del self._sessions[id(link)]
        problems = self._close(s)
        if problems:
            for text in problems[:5]:
                self.port.statustext(text[:50], 4)  # MAV_SEVERITY_WARNING
        return _ack(p)

    def _reset(self, link: Sender, p: Payload) -> Payload:
        entry = self._sessions.pop(id(link), None)
        if entry is not None:
            self._close(entry[1])
        return _ack(p)

    def _close(self, s: _Session) -> list[str]:
        data = s.stream.getvalue() if isinstance(s.stream, io.BytesIO) else b""
        s.stream.close()
        if not s.params_upload:
            return []
        assert self.params is not None
        return self.params.load(data)

    def _list(self, link: Sender, p: Payload) -> Payload:
        folder = self._path(p.text())
        if not folder.is_dir():
            return _nak(p, Err.EOF)  # PX4: a folder it cannot open ends the listing
        out = bytearray()
        names = sorted(os.listdir(folder))
        if p.offset > 0 and p.offset >= len(names):
            return _nak(p, Err.EOF)
        for name in names[p.offset :]:
            full = folder / name
            if full.is_symlink() or name.startswith("."):
                entry = b"S"  # PX4 skips hidden folders; a symlink may lead out of the root
            elif full.is_dir():
                entry = b"D" + name.encode()
            elif full.is_file():
                entry = b"F" + f"{name}\t{full.stat().st_size}".encode()
            else:
                entry = b"S"
            if len(out) + len(entry) + 1 > DATA_MAX:
                break
            out += entry + b"\0"
        return _ack(p, bytes(out))

    def _param_request(self, text: str) -> tuple[bool, bool] | None:
        """(is param.pck, with defaults) for an @PARAM path; None for any other path."""
        if not text.lstrip("/").startswith(PARAM_DIR):
            return None
        name, _, query = text.lstrip("/")[len(PARAM_DIR) :].lstrip("/").partition("?")
        if name != PARAM_FILE or self.params is None:
            raise _RefusedError(Err.FILE_NOT_FOUND)
        return True, query.lower().replace(" ", "") in ("withdefaults=1",)

    def _open_read(self, link: Sender, p: Payload) -> Payload:
        text = p.text()
        param = self._param_request(text)
        if param is not None:
            assert self.params is not None
            data = self.params.packed(param[1])
            stream: BinaryIO = io.BytesIO(data)
            size = len(data)
        else:
            path = self._path(text)
            if path.is_dir():
                raise OSError(errno.EISDIR, "is a directory")
            size = path.stat().st_size
            stream = open(path, "rb")
        return self._new_session(link, _Session(stream, size), p)

    def _open_write(self, link: Sender, p: Payload, create: bool) -> Payload:
        text = p.text()
        if text.lstrip("/").startswith(PARAM_DIR):
            name = text.lstrip("/")[len(PARAM_DIR) :].lstrip("/")
            if name not in ("", PARAM_FILE) or self.params is None:
                raise _RefusedError(Err.FILE_PROTECTED)
            return self._new_session(link, _Session(io.BytesIO(), 0, params_upload=True), p)
        path = self._path(text)
        flags = os.O_WRONLY | os.O_CREAT | (os.O_EXCL if create else 0)
        size = path.stat().st_size if path.exists() else 0
        fd = os.open(path, flags, 0o666)
        return self._new_session(link, _Session(os.fdopen(fd, "wb"), size), p)

    def _read(self, link: Sender, p: Payload) -> Payload:
        s = self._session(link, p)
        if p.offset >= s.size:
            return _nak(p, Err.EOF)
        s.stream.seek(p.offset)
        return _ack(p, s.stream.read(DATA_MAX), offset=p.offset)

    def _write(self, link: Sender, p: Payload) -> Payload:
        s = self._session(link, p)
        s.stream.seek(p.offset)
        n = s.stream.write(p.data[: p.size])
        s.size = max(s.size, p.offset + n)
        return _ack(p, n.to_bytes(4, "little"), offset=p.offset)

    def _on_path(self, p: Payload, op: Callable[[Path], object]) -> Payload:
        if p.text().lstrip("/").startswith(PARAM_DIR):
            raise _RefusedError(Err.FILE_PROTECTED)
        path = self._path(p.text())
        if path == self.root:
            raise _RefusedError(Err.FILE_PROTECTED)
        op(path)
        return _ack(p)

    def _rename(self, link: Sender, p: Payload) -> Payload:
        parts = p.data[: p.size].split(b"\0")
        if len(parts) < 2 or not parts[1]:
            raise OSError(errno.EINVAL, "no new path")
        old, new = (self._path(x.decode("utf-8", "replace")) for x in parts[:2])
        if self.root in (old, new):
            raise _RefusedError(Err.FILE_PROTECTED)
        os.rename(old, new)
        return _ack(p)

    def _crc32(self, link: Sender, p: Payload) -> Payload:
        path = self._path(p.text())
        # PX4's crc32part: the reflected 0xEDB88320 CRC from 0 with no final inversion (zlib's inverts both ends)
        crc = 0
        with open(path, "rb") as f:
            while chunk := f.read(65536):
                crc = zlib.crc32(chunk, crc ^ 0xFFFFFFFF) ^ 0xFFFFFFFF
        return _ack(p, crc.to_bytes(4, "little"))

    def _burst(self, link: Sender, p: Payload) -> Payload | None:
        s = self._session(link, p)
        s.burst_offset, s.burst_seq, s.burst_session = p.offset, p.seq + 1, p.session
        s.target = self._asker
        return None  # the data streams from poll

    def poll(self, now: float) -> None:
        for link, s in list(self._sessions.values()):
            if s.burst_offset is not None:
                s.used = now
            for _ in range(BURST):
                if s.burst_offset is None:
                    break
                off = s.burst_offset
                seq = s.burst_seq
                s.burst_seq += 1
                if off >= s.size:
                    s.burst_offset = None
                    nak = Payload(seq, s.burst_session, Op.NAK, 1, Op.BURST_READ_FILE, 1, off, bytes([Err.EOF]))
                    _send(link, nak, s.target)
                    break
                s.stream.seek(off)
                data = s.stream.read(DATA_MAX)
                last = off + len(data) >= s.size or len(data) < DATA_MAX
                s.burst_offset = None if last else off + len(data)
                _send(
                    link,
                    Payload(seq, s.burst_session, Op.ACK, len(data), Op.BURST_READ_FILE, int(last), off, data),
                    s.target,
                )


def _ack(p: Payload, data: bytes = b"", session: int | None = None, offset: int | None = None) -> Payload:
    return Payload(
        p.seq + 1,
        p.session if session is None else session,
        Op.ACK,
        len(data),
        p.opcode,
        0,
        p.offset if offset is None else offset,
        data,
    )


def _nak(p: Payload, err: Err, code: int = 0) -> Payload:
    data = bytes([err, code]) if err == Err.FAIL_ERRNO else bytes([err])
    return Payload(p.seq + 1, p.session, Op.NAK, len(data), p.opcode, 0, p.offset, data)


def _os_nak(p: Payload, exc: OSError) -> Payload:
    if exc.errno == errno.ENOENT:
        return _nak(p, Err.FILE_NOT_FOUND)
    if exc.errno == errno.EEXIST:
        return _nak(p, Err.FILE_EXISTS)
    return _nak(p, Err.FAIL_ERRNO, (exc.errno or errno.EIO) & 0xFF)


def _send(link: Sender, p: Payload, target: tuple[int, int]) -> None:
    # to the asking system and component (pymavlink's mavftp drops replies addressed to another component)
    link.mav.file_transfer_protocol_send(0, target[0], target[1], p.pack())


def _name(opcode: int) -> str:
    return Op(opcode).name if opcode in Op._value2member_map_ else str(opcode)

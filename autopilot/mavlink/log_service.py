"""Log download: LOG_REQUEST_LIST → LOG_ENTRY, LOG_REQUEST_DATA → LOG_DATA, LOG_REQUEST_END, LOG_ERASE, answered
as PX4's mavlink_log_handler answers them (docs/px4-compatibility.md, Logs).

Log ids are 0-based indices into the log folder's files, oldest first (autopilot.common.ulog.log_files); the list
is taken at the LOG_REQUEST_LIST. Without logs the answer is one LOG_ENTRY with num_logs 0. A data request streams
LOG_DATA of up to 90 bytes from ``ofs`` for ``count`` bytes (clamped to the file's end); a request at or beyond
the end gets one LOG_DATA with count 0. Entries and data stream from ``poll``, at most BURST messages per poll and
link, so a download never stalls the control loop. LOG_ERASE deletes every log but the one being written.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

from autopilot.common.ulog import log_files
from autopilot.mavlink.port import Handler, Port, Sender

log = logging.getLogger("autopilot.mavlink.logs")

CHUNK = 90  # LOG_DATA.data
BURST = 96  # LOG_DATA per poll and link (~8.6 kB; polls are ~5 ms apart: ≤ 1.7 MB/s)


@dataclass(frozen=True)
class LogFolder:
    """Where the logs are, and the logger's part in a download."""

    root: Path  # <storage>/log
    writing: Callable[[], Path | None] = lambda: None  # the log being written (never erased)
    flush: Callable[[], None] = lambda: None  # puts the log being written on disk up to now


@dataclass
class _Transfer:
    """One link's state: the list it asked for, the entries still to send, the file being sent."""

    link: Sender
    files: list[Path]
    entries: list[int] = field(default_factory=list)
    log_id: int = -1
    stream: BinaryIO | None = None
    ofs: int = 0
    remaining: int = 0
    sending: bool = False

    def close(self) -> None:
        if self.stream is not None:
            self.stream.close()
            self.stream = None
        self.log_id = -1
        self.sending = False


class LogService:
    def __init__(self, folder: LogFolder, port: Port) -> None:
        self.root = folder.root
        self.port = port
        self.writing = folder.writing
        self.flush = folder.flush
        self._transfers: dict[int, _Transfer] = {}

    def handlers(self) -> dict[str, Handler]:
        return {
            "LOG_REQUEST_LIST": self._list,
            "LOG_REQUEST_DATA": self._data,
            "LOG_REQUEST_END": self._end,
            "LOG_ERASE": self._erase,
        }

    def _list(self, link: Sender, msg: Any) -> None:
        t = self._transfers.get(id(link))
        if t is not None:
            t.close()
        self.flush()
        files = log_files(self.root)
        t = self._transfers[id(link)] = _Transfer(link, files)
        if not files:
            t.entries = [0]  # one LOG_ENTRY saying there are none
            return
        last = len(files) - 1
        start, end = min(msg.start, last), min(msg.end, last)
        t.entries = list(range(start, end + 1))

    def _data(self, link: Sender, msg: Any) -> None:
        t = self._transfers.get(id(link))
        if t is None or msg.id >= len(t.files):  # PX4: no list asked for, or no such log: no answer
            return
        t.entries = []
        if t.log_id != msg.id:
            t.close()
            try:
                t.stream = open(t.files[msg.id], "rb")
            except OSError as exc:
                log.warning("log %d: %s", msg.id, exc)
                return
            t.log_id = msg.id
        self.flush()
        assert t.stream is not None
        size = _size(t.files[msg.id])
        t.ofs = msg.ofs
        t.remaining = min(max(size - msg.ofs, 0), msg.count)
        t.sending = True

    def _end(self, link: Sender, msg: Any) -> None:
        t = self._transfers.pop(id(link), None)
        if t is not None:
            t.close()

    def _erase(self, link: Sender, msg: Any) -> None:
        for t in self._transfers.values():
            t.close()
        self._transfers.clear()
        keep = self.writing()
        for path in log_files(self.root):
            if path != keep:
                path.unlink(missing_ok=True)
        if self.root.is_dir():
            for d in self.root.iterdir():
                if d.is_dir() and (keep is None or d != keep.parent) and not any(d.iterdir()):
                    shutil.rmtree(d, ignore_errors=True)

    def poll(self, now: float) -> None:
        for t in self._transfers.values():
            mav = t.link.mav
            if t.entries:
                n = len(t.files)
                for i in t.entries[:BURST]:
                    size, date = (_size(t.files[i]), _mtime(t.files[i])) if n else (0, 0)
                    mav.log_entry_send(i, n, n - 1 if n else 0, date, size)
                del t.entries[:BURST]
                continue
            for _ in range(BURST):
                if not t.sending or t.stream is None:
                    break
                t.stream.seek(t.ofs)
                data = t.stream.read(min(CHUNK, t.remaining))
                mav.log_data_send(t.log_id, t.ofs, len(data), data.ljust(CHUNK, b"\0"))
                t.ofs += len(data)
                t.remaining -= len(data)
                if len(data) < CHUNK or t.remaining == 0:
                    t.sending = False


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0


def _mtime(path: Path) -> int:
    try:
        return int(path.stat().st_mtime)
    except OSError:
        return 0

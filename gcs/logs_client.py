"""Client side of log download (LOG_REQUEST_LIST / LOG_ENTRY, LOG_REQUEST_DATA / LOG_DATA, LOG_REQUEST_END,
LOG_ERASE): the list, a download that asks again for every gap until the file is whole, and erase."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

from gcs.link import Vehicle

TIMEOUT = 1.0
RETRIES = 5
CHUNK = 90  # LOG_DATA.data
REQUEST = 90 * 512  # bytes asked for at a time (~46 kB)


class LogClientError(RuntimeError):
    pass


class Entry(NamedTuple):
    id: int
    size: int  # bytes
    time_utc: int  # s since 1970 (0: unknown)


def entries(v: Vehicle) -> list[Entry]:
    """Every log the vehicle lists (an empty list when it has none)."""
    got: dict[int, Entry] = {}
    for _ in range(RETRIES):
        v.conn.mav.log_request_list_send(v.sysid, v.compid, 0, 0xFFFF)
        while True:
            msg = v.recv(["LOG_ENTRY"], TIMEOUT)
            if msg is None:
                break
            if msg.num_logs == 0:
                return []
            got[msg.id] = Entry(msg.id, msg.size, msg.time_utc)
            if len(got) == msg.num_logs:
                return sorted(got.values())
    if got:
        raise LogClientError(f"log list incomplete: {len(got)} entries")
    raise LogClientError("no answer to LOG_REQUEST_LIST")


def download(
    v: Vehicle, entry: Entry, path: str | os.PathLike, progress: Callable[[int, int], None] | None = None
) -> int:
    """Log ``entry`` into ``path`` (written only when complete); its size."""
    data = bytearray(entry.size)
    have = [False] * ((entry.size + CHUNK - 1) // CHUNK)
    done = 0
    try:
        while done < len(have):
            start = have.index(False)
            ofs = start * CHUNK
            count = min(REQUEST, entry.size - ofs)
            for attempt in range(RETRIES + 1):
                v.conn.mav.log_request_data_send(v.sysid, v.compid, entry.id, ofs, count)
                got_any = False
                while True:
                    msg = v.recv(["LOG_DATA"], TIMEOUT, lambda d: d.id == entry.id)
                    if msg is None:
                        break
                    got_any = True
                    k = msg.ofs // CHUNK
                    if msg.ofs % CHUNK or k >= len(have) or msg.count == 0:
                        continue
                    data[msg.ofs : msg.ofs + msg.count] = bytes(msg.data[: msg.count])
                    if not have[k]:
                        have[k] = True
                        done += 1
                        if progress:
                            progress(min(done * CHUNK, entry.size), entry.size)
                    if msg.ofs + msg.count >= ofs + count:
                        break
                if got_any:
                    break
                if attempt == RETRIES:
                    raise LogClientError(f"log {entry.id}: no LOG_DATA at offset {ofs}")
    finally:
        v.conn.mav.log_request_end_send(v.sysid, v.compid)
    Path(path).write_bytes(bytes(data))
    return entry.size


def erase(v: Vehicle) -> None:
    """LOG_ERASE (the protocol has no answer: the list is asked for again to see it done)."""
    v.conn.mav.log_erase_send(v.sysid, v.compid)

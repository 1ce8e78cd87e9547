"""Telemetry logs in the .tlog format of MAVProxy and QGroundControl: each message as a big-endian u64 of Unix
microseconds followed by its MAVLink frame. pymavlink reads them back (``mavlogdump.py``, ``mavutil``).

pymavlink's own ``setup_logfile`` logs only from serial-style links (its UDP class never writes it), so the
ground station records here: everything it receives, from every system on the link, and everything it sends.
"""

from __future__ import annotations

import os
import struct
import time
from typing import Any


class TlogWriter:
    def __init__(self, path: str | os.PathLike) -> None:
        self._f = open(path, "wb")
        self.count = 0

    def write(self, msg: Any) -> None:
        if self._f.closed or msg.get_type() == "BAD_DATA":
            return
        buf = msg.get_msgbuf()
        if buf:
            self._f.write(struct.pack(">Q", int(time.time() * 1e6)) + bytes(buf))
            self.count += 1

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

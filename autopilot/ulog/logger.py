"""The ULog logger: PX4's logger module (src/modules/logger/) for this vehicle.

Stepped once per control step with what the step produced (:class:`~autopilot.ulog.topics.LogInput`), it writes
each topic when its interval (PX4's default profile, or the high-rate one) has passed, straight to the file: a
flight of any length keeps the same memory. Timestamps are the vehicle's boot clock (simulated time in lockstep).

When it logs is SDLOG_MODE's: 0 from arming until disarming (each flight its own file), 1 from boot until the
first disarming (then as 0), 2 from boot until shutdown, 4 from the first arming until shutdown, -1 never; 3
(an RC AUX1 switch) logs as 0, this vehicle having no RC channels.

Files are PX4's: ``<root>/log/<YYYY-MM-DD>/<HH_MM_SS>.ulg`` from the clock of the host (PX4 SITL's realtime clock,
shifted by SDLOG_UTC_OFFSET), or ``<root>/log/sess<NNN>/log<NNN>.ulg`` without one.
"""

from __future__ import annotations

import logging
import shutil
import uuid
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import BinaryIO, NamedTuple

from autopilot import sdlog
from autopilot.common.ulog import INFO, ULogWriter, log_files
from autopilot.params import INT32, ParamStore
from autopilot.sdlog import LoggerParams
from autopilot.ulog.topics import TOPICS, LogInput, Topic

log = logging.getLogger("autopilot.ulog")

SYNC_PERIOD_US = 1_000_000  # a sync message and a flush to disk each second of log time
PARAM_CHECK_US = 1_000_000  # parameter changes are looked for (and logged) at this period
BUFFER = 64 * 1024  # bytes of file buffer between flushes


class ParamRow(NamedTuple):
    name: str
    value: float
    integer: bool
    default: float


@dataclass(frozen=True)
class Identity:
    """The info messages Flight Review reads (its "Vehicle" and "Software" panels)."""

    sys_name: str = "PX4"
    ver_hw: str = "PX4_SITL"
    ver_sw: str = "0" * 40  # PX4: the git hash; here none is known at run time
    ver_sw_release: int = (0 << 24) | (1 << 16) | (0 << 8) | 255  # 0.1.0 official, as AUTOPILOT_VERSION
    sys_os_name: str = "Linux"
    sys_toolchain: str = "CPython"
    sys_mcu: str = "SITL"
    sys_uuid: str = ""  # filled from the vehicle id when empty


def vehicle_uuid(sysid: int) -> str:
    """A stable UUID per vehicle id (PX4 derives it from the board's serial number)."""
    return uuid.uuid5(uuid.NAMESPACE_URL, f"asmc-autopilot/vehicle/{sysid}").hex


class Logger:
    def __init__(
        self,
        root: Path,
        params: Callable[[], LoggerParams],
        param_rows: Callable[[], Iterable[ParamRow]],
        sysid: int,
        identity: Identity = Identity(),
        clock: Callable[[], datetime | None] = datetime.utcnow,
    ) -> None:
        self.root = root / "log"
        self.params = params
        self.param_rows = param_rows
        self.sysid = sysid
        self.identity = identity if identity.sys_uuid else _with_uuid(identity, vehicle_uuid(sysid))
        self.clock = clock
        self.path: Path | None = None  # the file being written
        self._file: BinaryIO | None = None
        self._writer: ULogWriter | None = None
        self._subs: list[tuple[Topic, int, int]] = []  # (topic, msg_id, interval µs)
        self._due: list[int] = []  # per subscription: the time of its next sample
        self._next_sync = 0
        self._next_params = 0
        self._params_logged: dict[str, float] = {}
        self._session: Path | None = None
        self._was_armed = False
        self._ever_armed = False
        self._boot_log_done = False  # mode 1: the boot log ended at the first disarming

    # --- when to log -------------------------------------------------------------------------------------------

    def _wanted(self, armed: bool) -> bool:
        mode = self.params().mode
        if mode == sdlog.DISABLED:
            return False
        if mode == sdlog.BOOT_UNTIL_SHUTDOWN:
            return True
        if mode == sdlog.FIRST_ARM_UNTIL_SHUTDOWN:
            return self._ever_armed
        if mode == sdlog.BOOT_UNTIL_DISARM and not self._boot_log_done:
            return True
        return armed  # ARMED_UNTIL_DISARM, AUX1 (no RC here), and BOOT_UNTIL_DISARM after its boot log

    def step(self, inp: LogInput) -> None:
        armed = inp.tel.armed
        self._ever_armed |= armed
        if self._was_armed and not armed and self.params().mode == sdlog.BOOT_UNTIL_DISARM:
            self._boot_log_done = True
            self.stop()
        self._was_armed = armed
        wanted = self._wanted(armed)
        if wanted and self._writer is None:
            self.start(inp.t_us)
        elif not wanted and self._writer is not None:
            self.stop()
        if self._writer is not None:
            self._write(inp)

    # --- files -------------------------------------------------------------------------------------------------

    def _new_path(self) -> Path:
        now = self.clock()
        if now is not None:
            now += timedelta(minutes=self.params().utc_offset)
            folder = self.root / now.strftime("%Y-%m-%d")
            path = folder / now.strftime("%H_%M_%S.ulg")
            n = 1
            while path.exists():  # two logs in one second (PX4 would overwrite the first)
                path = folder / now.strftime(f"%H_%M_%S_{n}.ulg")
                n += 1
            return path
        if self._session is None:
            n = 1
            while (self.root / f"sess{n:03d}").exists():
                n += 1
            self._session = self.root / f"sess{n:03d}"
        n = 1
        while (self._session / f"log{n:03d}.ulg").exists():
            n += 1
        return self._session / f"log{n:03d}.ulg"

    def _prune(self) -> None:
        """SDLOG_DIRS_MAX: delete the oldest folders beyond the limit (the one being written never)."""
        limit = self.params().dirs_max
        if limit <= 0 or not self.root.is_dir():
            return
        dirs = sorted(d for d in self.root.iterdir() if d.is_dir())
        for d in dirs[: max(0, len(dirs) - limit)]:
            if self.path is None or d != self.path.parent:
                shutil.rmtree(d, ignore_errors=True)

    def start(self, t_us: int) -> None:
        p = self.params()
        self.path = self._new_path()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._prune()
        self._file = open(self.path, "wb", buffering=BUFFER)
        w = self._writer = ULogWriter(self._file, t_us, default_parameters=True)
        high = bool(p.profile & sdlog.PROFILE_HIGH_RATE)
        topics = [t for t in TOPICS if p.profile & (sdlog.PROFILE_DEFAULT | sdlog.PROFILE_HIGH_RATE)]
        for t in topics:
            w.add_format(t.fmt)
        ident = self.identity
        for key in ("sys_name", "ver_hw", "ver_sw", "sys_os_name", "sys_toolchain", "sys_mcu"):
            w.info(key, getattr(ident, key))
        w.info("ver_sw_release", ident.ver_sw_release)
        if p.uuid:
            w.info("sys_uuid", ident.sys_uuid)
        w.info("time_ref_utc", p.utc_offset * 60)
        w.info_multi("boot_console_output", f"vehicle {self.sysid}: ULog logger started (SDLOG_MODE {p.mode})\n")
        self._params_logged = {}
        for row in self.param_rows():
            w.parameter(row.name, row.value, row.integer)
            w.parameter_default(row.name, row.default, row.integer)
            self._params_logged[row.name] = row.value
        self._subs = []
        for t in topics:
            interval = t.high_rate_ms if high and t.high_rate_ms is not None else t.interval_ms
            self._subs.append((t, w.add_logged(t.fmt), interval * 1000))
        self._due = [t_us] * len(self._subs)
        self._next_sync = t_us
        self._next_params = t_us + PARAM_CHECK_US
        w.logged_string(INFO, "logging started", t_us)
        log.info("logging to %s", self.path)

    def stop(self) -> None:
        if self._file is None:
            return
        self._file.close()
        log.info("log %s closed (%d bytes)", self.path, self.path.stat().st_size if self.path else 0)
        self._file = self._writer = None
        self.path = None

    def close(self) -> None:
        """Shutdown: the file is complete on disk."""
        self.stop()

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    # --- data --------------------------------------------------------------------------------------------------

    def _write(self, inp: LogInput) -> None:
        w = self._writer
        assert w is not None
        t = inp.t_us
        due = self._due
        for k, (topic, msg_id, interval) in enumerate(self._subs):
            if t < due[k]:
                continue
            values = topic.sample(inp)
            if values is None:
                continue
            w.data(msg_id, topic.fmt, values)
            # PX4's interval: the next sample at least ``interval`` after this one (on the step grid)
            due[k] = t + interval
        if t >= self._next_params:
            self._next_params = t + PARAM_CHECK_US
            for row in self.param_rows():
                if self._params_logged.get(row.name) != row.value:
                    w.parameter(row.name, row.value, row.integer)
                    self._params_logged[row.name] = row.value
        if t >= self._next_sync:
            self._next_sync = t + SYNC_PERIOD_US
            w.sync()
            self.flush()

    def text(self, level: int, text: str, t_us: int) -> None:
        """A logged string ('L'): PX4 logs every mavlink_log message (the status texts)."""
        if self._writer is not None:
            self._writer.logged_string(level, text, t_us)

    def logs(self) -> list[Path]:
        """Every log file under the root, oldest first (the one being written included)."""
        return log_files(self.root)


def _with_uuid(identity: Identity, value: str) -> Identity:
    return Identity(**{**identity.__dict__, "sys_uuid": value})


def param_rows(store: ParamStore, defaults: list[float]) -> Callable[[], list[ParamRow]]:
    """The parameter table as the logger reads it; ``defaults``: the values before any were set (see
    :func:`defaults`)."""
    kinds = [p.kind == INT32 for p in store.params]
    names = [p.name for p in store.params]

    def rows() -> list[ParamRow]:
        return [ParamRow(names[i], store.value(i), kinds[i], defaults[i]) for i in range(len(names))]

    return rows


def defaults(store: ParamStore) -> list[float]:
    """The values in force now, taken as the defaults: call before a parameter file is applied."""
    return [store.value(i) for i in range(len(store))]

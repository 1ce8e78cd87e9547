"""State and rendering behind ``python -m gcs monitor``: a live dashboard for one vehicle (pure, no I/O).

The caller feeds every received pymavlink message with ``dash.update(msg, now)`` (``now`` from
``time.monotonic()``) and shows ``dash.render()`` in a ``rich.live.Live`` a few times a second; ``dash.snapshot()``
is the same state as a JSON-serialisable dict (``monitor --json``). Fields not received yet show as "—" (None in
the snapshot). ``render`` and ``snapshot`` take the time from their ``now`` argument, else from ``clock`` (default
``time.monotonic``), so the heartbeat age keeps growing while the link is silent.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from rich.console import Console, ConsoleOptions, Group, RenderableType, RenderResult
from rich.panel import Panel
from rich.progress_bar import ProgressBar
from rich.table import Table
from rich.text import Text

from autopilot.common import asmc_debug, fields
from autopilot.common.modes import LandedState
from autopilot.common.rotations import (
    euler_zyx_from_quat,
    quat_conj,
    quat_from_euler_zyx,
    quat_mul,
    quat_normalize,
    rotvec_from_quat,
)
from autopilot.common.vehicle_status import autopilot_heartbeat
from gcs.link import m

DASH = "—"
STALE_S = 3.0  # heartbeat older than this: the whole display is marked stale
STATUSTEXTS = 8
TOP_RATES = 10
TWO_COLUMNS_MIN_WIDTH = 80
WIDE_PANEL_MIN_WIDTH = 100  # ASMC shows the Gibbs vector and torque too when the dashboard is at least this wide
NO_MISSION_TOTAL = 0xFFFF
ASMC_NAMES = dict(zip(asmc_debug.NAMES, ("s", "ka", "g", "torque")))  # the vehicle's DEBUG_VECT names
AXES = ("x", "y", "z")

_SEVERITY_STYLE = {0: "bold red", 1: "bold red", 2: "bold red", 3: "red", 4: "yellow", 5: "cyan", 6: "", 7: "dim"}


def _enum_name(enum: str, value: int | None, prefix: str = "") -> str | None:
    """The MAVLink name of ``value`` in ``enum`` (without ``prefix``), or the number as text if unknown."""
    if value is None:
        return None
    entry = m.enums.get(enum, {}).get(value)
    return entry.name.removeprefix(prefix) if entry is not None else str(value)


def _num(x: Any) -> float | None:
    """A finite float, or None (NaN, inf, missing): what the snapshot stores and what renders as "—"."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _fmt(x: float | None, spec: str = ".2f", unit: str = "") -> str:
    return DASH if x is None else f"{x:{spec}}{unit}"


def _text(value: Any) -> str:
    return fields.text(value).strip()


class _Rate:
    """Arrival times of one message type within the sliding window."""

    __slots__ = ("count", "times")

    def __init__(self) -> None:
        self.times: deque[float] = deque()
        self.count = 0

    def prune(self, now: float, window: float) -> None:
        while self.times and self.times[0] <= now - window:
            self.times.popleft()

    def hz(self, now: float, window: float) -> float:
        self.prune(now, window)
        n = len(self.times)
        if n == 0:
            return 0.0
        if n == 1:
            return 1.0 / window
        span = max(now, self.times[-1]) - self.times[0]
        return (n - 1) / span if span > 0 else 0.0


class Dashboard:
    """Telemetry of vehicle ``sysid`` as the ``monitor`` command shows it; rates and loss over ``window`` seconds."""

    def __init__(self, sysid: int, window: float = 5.0, clock: Callable[[], float] | None = time.monotonic) -> None:
        if not window > 0:
            raise ValueError("window must be > 0")
        self.sysid, self.window, self.clock = sysid, window, clock
        self.last_now: float | None = None
        # link
        self._rates: dict[str, _Rate] = {}
        self._last_seq: dict[int, int] = {}  # per source component
        self._seq_events: deque[tuple[float, int]] = deque()  # (now, packets lost just before this one)
        self._win_received = self._win_lost = 0
        self.received = self.lost = 0  # totals since start
        self.link_errors = 0  # BAD_DATA and messages that could not be read
        self.ignored = 0  # messages of other systems
        # vehicle
        self.last_heartbeat: float | None = None
        self.autopilot: int | None = None
        self.vehicle_type: int | None = None
        self.base_mode: int | None = None
        self.custom_mode: int | None = None
        self.mode: str | int | None = None
        self.armed: bool | None = None
        self.system_status: int | None = None
        self.landed: int | None = None
        self.battery_voltage: float | None = None
        self.battery_current: float | None = None
        self.battery_remaining: float | None = None
        self.sensors_unhealthy: list[str] | None = None
        # attitude (degrees)
        self.euler: tuple[float, float, float] | None = None
        self.body_rates: tuple[float, float, float] | None = None
        self.q: tuple[float, float, float, float] | None = None  # from ATTITUDE_QUATERNION
        self.q_target: tuple[float, float, float, float] | None = None
        self.thrust: float | None = None
        # position
        self.local: tuple[float, ...] | None = None  # x, y, z, vx, vy, vz
        self.lat: float | None = None
        self.lon: float | None = None
        self.alt_amsl: float | None = None
        self.rel_alt: float | None = None
        self.ground_speed: float | None = None
        self.climb: float | None = None
        self.heading: float | None = None
        self.gps_fix: int | None = None
        self.satellites: int | None = None
        self.home: tuple[float, float, float] | None = None
        # mission
        self.mission_seq: int | None = None
        self.mission_total: int | None = None
        self.mission_state: int | None = None
        self.mission_reached: int | None = None
        # ASMC and texts
        self.asmc: dict[str, tuple[float | None, float | None, float | None]] = {}
        self.statustexts: deque[dict[str, Any]] = deque(maxlen=STATUSTEXTS)

    # --- input ----------------------------------------------------------------------------------------------------

    def update(self, msg: Any, now: float) -> None:
        """Take one received pymavlink message; ``now`` is the (monotonic) time it arrived."""
        mtype = msg.get_type()
        if mtype == "BAD_DATA":
            self.link_errors += 1
            return
        if msg.get_srcSystem() != self.sysid:
            self.ignored += 1
            return
        self.last_now = now if self.last_now is None else max(self.last_now, now)
        rate = self._rates.get(mtype)
        if rate is None:
            rate = self._rates[mtype] = _Rate()
        rate.count += 1
        rate.times.append(now)
        rate.prune(now, self.window)
        self._track_seq(msg, now)
        handler = getattr(self, "_on_" + mtype.lower(), None)
        if handler is not None:
            try:
                handler(msg, now)
            except (AttributeError, TypeError, ValueError, KeyError, IndexError):
                self.link_errors += 1  # a message without the fields its type promises: count it, keep running

    def _track_seq(self, msg: Any, now: float) -> None:
        comp, seq = msg.get_srcComponent(), msg.get_seq()
        last = self._last_seq.get(comp)
        if last is not None and seq == last:
            return  # a duplicate (the same packet over two routes), neither received nor lost
        lost = 0 if last is None else (seq - last - 1) % 256
        self._last_seq[comp] = seq
        self.received += 1
        self.lost += lost
        self._seq_events.append((now, lost))
        self._win_received += 1
        self._win_lost += lost
        self._prune_seq(now)

    def _prune_seq(self, now: float) -> None:
        ev = self._seq_events
        while ev and ev[0][0] <= now - self.window:
            _, lost = ev.popleft()
            self._win_received -= 1
            self._win_lost -= lost

    def _on_heartbeat(self, msg: Any, now: float) -> None:
        hb = autopilot_heartbeat(msg)
        if hb is None:
            return  # a camera, gimbal or companion computer of this system, not the autopilot
        self.last_heartbeat = now
        self.autopilot, self.vehicle_type = hb.autopilot, hb.vehicle_type
        self.base_mode, self.custom_mode = hb.base_mode, hb.custom_mode
        self.armed, self.system_status = hb.armed, hb.system_status
        self.mode = hb.mode if hb.mode is not None else hb.custom_mode

    def _on_sys_status(self, msg: Any, now: float) -> None:
        if msg.voltage_battery != 0xFFFF:
            self.battery_voltage = msg.voltage_battery / 1000.0
        self.battery_current = msg.current_battery / 100.0 if msg.current_battery >= 0 else None
        self.battery_remaining = float(msg.battery_remaining) if msg.battery_remaining >= 0 else None
        bad = msg.onboard_control_sensors_enabled & ~msg.onboard_control_sensors_health
        names = m.enums["MAV_SYS_STATUS_SENSOR"]
        self.sensors_unhealthy = [
            names[bit].name.removeprefix("MAV_SYS_STATUS_SENSOR_").removeprefix("MAV_SYS_STATUS_")
            if bit in names
            else hex(bit)
            for bit in (1 << i for i in range(32))
            if bad & bit
        ]

    def _on_battery_status(self, msg: Any, now: float) -> None:
        cells = [v for v in msg.voltages if v != 0xFFFF]
        if cells:
            self.battery_voltage = sum(cells) / 1000.0
        self.battery_current = msg.current_battery / 100.0 if msg.current_battery >= 0 else None
        self.battery_remaining = float(msg.battery_remaining) if msg.battery_remaining >= 0 else None

    def _on_extended_sys_state(self, msg: Any, now: float) -> None:
        self.landed = msg.landed_state

    def _on_attitude(self, msg: Any, now: float) -> None:
        self.euler = (msg.roll, msg.pitch, msg.yaw)
        self.body_rates = (msg.rollspeed, msg.pitchspeed, msg.yawspeed)

    def _on_attitude_quaternion(self, msg: Any, now: float) -> None:
        self.q = _unit((msg.q1, msg.q2, msg.q3, msg.q4))
        if "ATTITUDE" not in self._rates:
            self.body_rates = (msg.rollspeed, msg.pitchspeed, msg.yawspeed)

    def _on_attitude_target(self, msg: Any, now: float) -> None:
        self.q_target = _unit(tuple(msg.q))
        self.thrust = _num(msg.thrust)

    def _on_local_position_ned(self, msg: Any, now: float) -> None:
        self.local = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz)
        if "VFR_HUD" not in self._rates:
            self.ground_speed = math.hypot(msg.vx, msg.vy)

    def _on_global_position_int(self, msg: Any, now: float) -> None:
        self.lat, self.lon = msg.lat * 1e-7, msg.lon * 1e-7
        self.alt_amsl, self.rel_alt = msg.alt * 1e-3, msg.relative_alt * 1e-3
        if msg.hdg != 0xFFFF:
            self.heading = msg.hdg / 100.0

    def _on_gps_raw_int(self, msg: Any, now: float) -> None:
        self.gps_fix = msg.fix_type
        self.satellites = msg.satellites_visible if msg.satellites_visible != 255 else None

    def _on_home_position(self, msg: Any, now: float) -> None:
        self.home = (msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)

    def _on_vfr_hud(self, msg: Any, now: float) -> None:
        self.ground_speed, self.climb = msg.groundspeed, msg.climb
        self.heading = float(msg.heading)

    def _on_mission_current(self, msg: Any, now: float) -> None:
        self.mission_seq = msg.seq
        self.mission_total = None if msg.total in (0, NO_MISSION_TOTAL) else msg.total
        self.mission_state = msg.mission_state

    def _on_mission_item_reached(self, msg: Any, now: float) -> None:
        self.mission_reached = msg.seq

    def _on_debug_vect(self, msg: Any, now: float) -> None:
        key = ASMC_NAMES.get(_text(msg.name))
        if key is not None:
            self.asmc[key] = (_num(msg.x), _num(msg.y), _num(msg.z))

    def _on_statustext(self, msg: Any, now: float) -> None:
        text, chunk_id, chunk_seq = _text(msg.text), getattr(msg, "id", 0), getattr(msg, "chunk_seq", 0)
        last = self.statustexts[-1] if self.statustexts else None
        if chunk_id and chunk_seq > 0 and last is not None and last["id"] == chunk_id:
            last["text"] += text  # MAVLink 2 long text continued (STATUSTEXT.id / chunk_seq)
            return
        self.statustexts.append({"time": now, "severity": msg.severity, "text": text, "id": chunk_id})

    # --- derived state --------------------------------------------------------------------------------------------

    def _now(self, now: float | None) -> float:
        if now is None:
            now = self.clock() if self.clock is not None else (self.last_now or 0.0)
        # a clock behind the messages' times (another clock than update's) must not give negative ages
        return now if self.last_now is None else max(now, self.last_now)

    def heartbeat_age(self, now: float | None = None) -> float | None:
        return None if self.last_heartbeat is None else self._now(now) - self.last_heartbeat

    def is_stale(self, now: float | None = None) -> bool:
        age = self.heartbeat_age(now)
        return age is None or age > STALE_S

    def loss_pct(self, now: float | None = None) -> float | None:
        """Lost packets over the window as a percentage of sent ones (from sequence gaps), None before any."""
        self._prune_seq(self._now(now))
        total = self._win_received + self._win_lost
        return 100.0 * self._win_lost / total if total else None

    def rates(self, now: float | None = None) -> dict[str, float]:
        """Message rates in Hz over the window, highest first (types seen earlier but silent now at 0)."""
        t = self._now(now)
        hz = {k: r.hz(t, self.window) for k, r in self._rates.items()}
        return dict(sorted(hz.items(), key=lambda kv: (-kv[1], kv[0])))

    def attitude_deg(self) -> tuple[float, float, float] | None:
        if self.euler is not None:
            return _deg3(self.euler)
        return _deg3(euler_zyx_from_quat(self.q)) if self.q is not None else None

    def target_deg(self) -> tuple[float, float, float] | None:
        return _deg3(euler_zyx_from_quat(self.q_target)) if self.q_target is not None else None

    def error_deg(self) -> float | None:
        """Angle of q_target⁻¹ ⊗ q (ATTITUDE_QUATERNION, else the quaternion of ATTITUDE's Euler angles)."""
        q = self.q if self.q is not None else (quat_from_euler_zyx(*self.euler) if self.euler is not None else None)
        if q is None or self.q_target is None:
            return None
        r = rotvec_from_quat(quat_mul(quat_conj(self.q_target), q))
        return math.degrees(math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]))

    def mission_progress(self) -> float | None:
        """Fraction of the mission done: the items before the current one, all of them once complete."""
        if self.mission_total is None or self.mission_seq is None:
            return None
        if self.mission_state == m.MISSION_STATE_COMPLETE:
            return 1.0
        return max(0.0, min(1.0, self.mission_seq / self.mission_total))

    # --- output ---------------------------------------------------------------------------------------------------

    def snapshot(self, now: float | None = None) -> dict[str, Any]:
        """The current state as plain JSON types (no NaN: missing or non-finite values are None)."""
        t = self._now(now)
        att, tgt = self.attitude_deg(), self.target_deg()
        local = self.local or (None,) * 6
        return {
            "sysid": self.sysid,
            "mode": self.mode,
            "custom_mode": self.custom_mode,
            "armed": self.armed,
            "landed": _landed_name(self.landed),
            "system_status": _enum_name("MAV_STATE", self.system_status),
            "autopilot": _enum_name("MAV_AUTOPILOT", self.autopilot),
            "type": _enum_name("MAV_TYPE", self.vehicle_type),
            "stale": self.is_stale(t),
            "link": {
                "loss_pct": self.loss_pct(t),
                "received": self.received,
                "lost": self.lost,
                "errors": self.link_errors,
                "ignored": self.ignored,
                "heartbeat_age_s": self.heartbeat_age(t),
                "rates": self.rates(t),
                "counts": {k: r.count for k, r in self._rates.items()},
            },
            "attitude": {
                "roll": _num(att[0]) if att else None,
                "pitch": _num(att[1]) if att else None,
                "yaw": _num(att[2]) if att else None,
                "target_roll": _num(tgt[0]) if tgt else None,
                "target_pitch": _num(tgt[1]) if tgt else None,
                "target_yaw": _num(tgt[2]) if tgt else None,
                "error_deg": _num(self.error_deg()),
                "rates_dps": [_num(math.degrees(v)) for v in self.body_rates] if self.body_rates else None,
                "thrust": self.thrust,
            },
            "position": {
                **{k: _num(v) for k, v in zip(("x", "y", "z", "vx", "vy", "vz"), local)},
                "rel_alt": _num(self.rel_alt),
                "alt_amsl": _num(self.alt_amsl),
                "lat": _num(self.lat),
                "lon": _num(self.lon),
                "ground_speed": _num(self.ground_speed),
                "climb": _num(self.climb),
                "heading": _num(self.heading),
                "gps_fix": _enum_name("GPS_FIX_TYPE", self.gps_fix),
                "satellites": self.satellites,
                "home": dict(zip(("lat", "lon", "alt"), self.home)) if self.home else None,
            },
            "mission": {
                "seq": self.mission_seq,
                "total": self.mission_total,
                "state": _enum_name("MISSION_STATE", self.mission_state),
                "last_reached": self.mission_reached,
                "progress": self.mission_progress(),
            },
            "asmc": {k: list(self.asmc[k]) if k in self.asmc else None for k in ASMC_NAMES.values()},
            "battery": {
                "voltage": _num(self.battery_voltage),
                "current": _num(self.battery_current),
                "remaining_pct": _num(self.battery_remaining),
            },
            "sensors_unhealthy": list(self.sensors_unhealthy) if self.sensors_unhealthy is not None else None,
            "statustexts": [
                {"severity": _enum_name("MAV_SEVERITY", s["severity"]), "text": s["text"], "age_s": t - s["time"]}
                for s in self.statustexts
            ],
        }

    def render(self, now: float | None = None) -> RenderableType:
        """The dashboard as a rich renderable: two columns of panels from 80 characters wide, one below.

        The panels are built here, from the state at this moment, so a ``Live`` refreshing from another thread
        never reads the dashboard while ``update`` changes it.
        """
        t = self._now(now)
        stale = self.is_stale(t)
        return _View(
            vehicle=self._vehicle_panel(t, stale),
            link=self._link_panel(t, stale),
            attitude=self._attitude_panel(stale),
            position=self._position_panel(stale),
            mission=self._mission_panel(stale),
            asmc=(self._asmc_panel(stale, wide=False), self._asmc_panel(stale, wide=True)),
            texts=self._texts_panel(t, stale),
        )

    # --- panels ---------------------------------------------------------------------------------------------------

    def _vehicle_panel(self, t: float, stale: bool) -> Panel:
        g = _kv()
        who = f"{self.sysid}"
        if self.vehicle_type is not None:
            who += f"  {_enum_name('MAV_TYPE', self.vehicle_type, 'MAV_TYPE_')}"
            who += f" / {_enum_name('MAV_AUTOPILOT', self.autopilot, 'MAV_AUTOPILOT_')}"
        g.add_row("sysid", who)
        g.add_row("mode", Text(DASH if self.mode is None else str(self.mode), style="bold"))
        if self.armed is None:
            g.add_row("armed", DASH)
        else:
            g.add_row("armed", Text("ARMED", style="bold red") if self.armed else Text("disarmed", style="green"))
        g.add_row("landed", _landed_name(self.landed) or DASH)
        g.add_row("status", _enum_name("MAV_STATE", self.system_status, "MAV_STATE_") or DASH)
        batt = f"{_fmt(self.battery_voltage, '.2f', ' V')}  {_fmt(self.battery_remaining, '.0f', ' %')}"
        if self.battery_current is not None:
            batt += f"  {self.battery_current:.1f} A"
        g.add_row("battery", batt)
        if self.sensors_unhealthy is None:
            g.add_row("health", DASH)
        elif self.sensors_unhealthy:
            g.add_row("health", Text(", ".join(self.sensors_unhealthy), style="yellow"))
        else:
            g.add_row("health", Text("OK", style="green"))
        age = self.heartbeat_age(t)
        if age is None:
            g.add_row("heartbeat", Text("none yet", style="red"))
        else:
            g.add_row("heartbeat", Text(f"{age:.1f} s ago", style="red" if stale else ""))
        title = "Vehicle"
        if stale:
            title += " [bold red]STALE[/]" if age is not None else " [red](no heartbeat)[/]"
        return _panel(g, title, stale)

    def _link_panel(self, t: float, stale: bool) -> Panel:
        loss = self.loss_pct(t)
        head = _kv()
        style = "green" if loss is not None and loss < 1.0 else "yellow" if loss is not None and loss < 10.0 else "red"
        head.add_row("loss", Text(_fmt(loss, ".1f", " %"), style=style if loss is not None else ""))
        head.add_row("packets", f"rx {self.received}  lost {self.lost}  errors {self.link_errors}")
        rates = self.rates(t)
        table = Table(box=None, pad_edge=False, show_edge=False, expand=False)
        table.add_column("message")
        table.add_column("Hz", justify="right")
        table.add_column("count", justify="right")
        for name, hz in list(rates.items())[:TOP_RATES]:
            table.add_row(name, f"{hz:.1f}", str(self._rates[name].count))
        if len(rates) > TOP_RATES:
            table.add_row(Text(f"… {len(rates) - TOP_RATES} more", style="dim"), "", "")
        if not rates:
            table.add_row(DASH, DASH, DASH)
        return _panel(Group(head, table), f"Link ({self.window:g} s)", stale)

    def _attitude_panel(self, stale: bool) -> Panel:
        att, tgt = self.attitude_deg(), self.target_deg()
        rates = _deg3(self.body_rates) if self.body_rates is not None else None
        table = Table(box=None, pad_edge=False, show_edge=False)
        for col in ("°", "actual", "target", "rate °/s"):
            table.add_column(col, justify="right" if col != "°" else "left")
        for i, axis in enumerate(("roll", "pitch", "yaw")):
            table.add_row(
                axis,
                _fmt(att[i] if att else None, ".1f"),
                _fmt(tgt[i] if tgt else None, ".1f"),
                _fmt(rates[i] if rates else None, ".1f"),
            )
        err = _num(self.error_deg())
        foot = _kv()
        foot.add_row("error", Text(_fmt(err, ".2f", "°"), style="bold" if err is not None else ""))
        foot.add_row("thrust", _fmt(self.thrust, ".2f"))
        return _panel(Group(table, foot), "Attitude", stale)

    def _position_panel(self, stale: bool) -> Panel:
        g = _kv()
        loc = self.local
        g.add_row("NED pos", DASH if loc is None else f"{loc[0]:.2f}  {loc[1]:.2f}  {loc[2]:.2f} m")
        g.add_row("NED vel", DASH if loc is None else f"{loc[3]:.2f}  {loc[4]:.2f}  {loc[5]:.2f} m/s")
        g.add_row("rel alt", _fmt(self.rel_alt, ".2f", " m"))
        g.add_row("ground speed", _fmt(self.ground_speed, ".2f", " m/s"))
        g.add_row("climb", _fmt(self.climb, ".2f", " m/s"))
        g.add_row("heading", _fmt(self.heading, ".0f", "°"))
        g.add_row("lat, lon", DASH if self.lat is None else f"{self.lat:.7f}, {self.lon:.7f}")
        g.add_row("AMSL", _fmt(self.alt_amsl, ".2f", " m"))
        gps = _enum_name("GPS_FIX_TYPE", self.gps_fix, "GPS_FIX_TYPE_")
        if gps is not None and self.satellites is not None:
            gps += f", {self.satellites} sats"
        g.add_row("GPS", gps or DASH)
        return _panel(g, "Position", stale)

    def _mission_panel(self, stale: bool) -> Panel:
        g = _kv()
        total, seq = self.mission_total, self.mission_seq
        if seq is None:
            current = DASH
        elif total is None:
            current = "no mission"
        else:
            current = f"{seq + 1}/{total}  (seq {seq})"
        g.add_row("item", current)
        g.add_row("state", _enum_name("MISSION_STATE", self.mission_state, "MISSION_STATE_") or DASH)
        g.add_row("reached", DASH if self.mission_reached is None else f"seq {self.mission_reached}")
        progress = self.mission_progress()
        if progress is None:
            g.add_row("progress", DASH)
        else:
            bar = Table.grid(padding=(0, 1))
            bar.add_column(ratio=1)
            bar.add_column(justify="right")
            bar.add_row(ProgressBar(total=1.0, completed=progress), f"{100 * progress:.0f} %")
            g.add_row("progress", bar)
        return _panel(g, "Mission", stale)

    def _asmc_panel(self, stale: bool, wide: bool) -> Panel:
        keys = ("s", "ka", "g", "torque") if wide else ("s", "ka")
        heads = {"s": "s", "ka": "Ka", "g": "g (Gibbs)", "torque": "τ N m"}
        table = Table(box=None, pad_edge=False, show_edge=False)
        table.add_column("axis")
        for k in keys:
            table.add_column(heads[k], justify="right")
        for i, axis in enumerate(AXES):
            cells = []
            for k in keys:
                if k not in self.asmc:
                    cells.append(DASH)
                else:
                    v = self.asmc[k][i]
                    cells.append("n/a" if v is None else f"{v:.5g}")
            table.add_row(axis, *cells)
        return _panel(table, "ASMC", stale)

    def _texts_panel(self, t: float, stale: bool) -> Panel:
        table = Table.grid(padding=(0, 1))
        table.add_column(justify="right", style="dim", no_wrap=True)
        table.add_column(no_wrap=True)
        table.add_column(ratio=1)
        for s in self.statustexts:
            sev = _enum_name("MAV_SEVERITY", s["severity"], "MAV_SEVERITY_")
            style = _SEVERITY_STYLE.get(s["severity"], "")
            table.add_row(f"{t - s['time']:.0f} s", Text(sev or "", style=style), Text(s["text"], style=style))
        if not self.statustexts:
            table.add_row("", DASH, "")
        return _panel(table, "Status texts", stale)


class _View:
    """The built panels, laid out for the width rich renders them at."""

    def __init__(self, vehicle, link, attitude, position, mission, asmc, texts) -> None:
        self.vehicle, self.link, self.attitude, self.position = vehicle, link, attitude, position
        self.mission, self.asmc, self.texts = mission, asmc, texts

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        width = options.max_width
        asmc = self.asmc[1] if width >= WIDE_PANEL_MIN_WIDTH else self.asmc[0]
        if width < TWO_COLUMNS_MIN_WIDTH:
            yield Group(self.vehicle, self.link, self.attitude, self.position, self.mission, asmc, self.texts)
            return
        grid = Table.grid(expand=True)
        grid.add_column(ratio=1)
        grid.add_column(ratio=1)
        grid.add_row(self.vehicle, self.attitude)
        grid.add_row(self.link, self.position)
        grid.add_row(self.mission, asmc)
        yield grid
        yield self.texts


def _unit(q: tuple[float, ...]) -> tuple[float, float, float, float] | None:
    try:
        return quat_normalize((float(q[0]), float(q[1]), float(q[2]), float(q[3])))
    except ValueError:
        return None  # all zeros or NaN: "no target"


def _deg3(v: tuple[float, float, float]) -> tuple[float, float, float]:
    return (math.degrees(v[0]), math.degrees(v[1]), math.degrees(v[2]))


def _landed_name(value: int | None) -> str | None:
    if value is None:
        return None
    try:
        return LandedState(value).name
    except ValueError:
        return str(value)


def _kv() -> Table:
    g = Table.grid(padding=(0, 2))
    g.add_column(style="dim", no_wrap=True)
    g.add_column()
    return g


def _panel(body: RenderableType, title: str, stale: bool) -> Panel:
    return Panel(
        body, title=title, title_align="left", border_style="dim" if stale else "blue", style="dim" if stale else ""
    )

"""The MAVLink vehicle interface: links, a dispatch table to the microservices, telemetry streams, status texts.

Everything runs on the autopilot's main thread. ``poll(now)`` is called from the control loop between steps, so
commands change the flight controller only between two control steps. Rates and link supervision are on wall
time; time fields carry simulated time (docs/conventions.md, Clocks).

Each service registers the message types it handles (``handlers()``) and sees only its :class:`Port`; this
module owns the links, routes each message addressed to this vehicle to its one handler, forwards what is not
for this vehicle alone to its other links (PX4's rule, ``_forward``), and is the single consumer of the vehicle's
news (status texts, mission items reached).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

from autopilot.commander import News
from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink import dialect
from autopilot.mavlink.battery_service import BatteryService
from autopilot.mavlink.commands import CommandService
from autopilot.mavlink.failure_injection import inject_failure
from autopilot.mavlink.follow_target_service import FollowTargetService
from autopilot.mavlink.ftp_service import FtpService
from autopilot.mavlink.gcs_link import GcsLinkService
from autopilot.mavlink.link import Endpoint, Link, accepted_when_signing, frame_source
from autopilot.mavlink.log_service import LogFolder, LogService
from autopilot.mavlink.manual_control_service import ManualControlService
from autopilot.mavlink.mission_service import MissionService
from autopilot.mavlink.offboard_service import OffboardService
from autopilot.mavlink.param_pck import StoreParamFiles
from autopilot.mavlink.params_service import ParamService
from autopilot.mavlink.port import Handler, Port, Vehicle
from autopilot.mavlink.standard_modes import StandardModesService, request_available_modes, set_standard_mode
from autopilot.mavlink.telemetry import Telemetry
from autopilot.params import ParamStore

log = logging.getLogger("autopilot.mavlink")

COMPID = 1  # this vehicle's one component, the autopilot (MAV_COMP_ID_AUTOPILOT1)


class NewsSource(Vehicle, Protocol):
    """A vehicle whose news this interface reports (the flight controller)."""

    def take_news(self) -> News: ...


def stream_clock(clock: float, last: tuple[float, float] | None, wall: float, sim: float) -> float:
    """The time streams are paced on, after a poll at (``wall``, ``sim``) s; ``last``: the previous poll's. PX4
    paces its streams on its own clock, the lockstep one, so a simulation run at twice real time streams at twice
    the wall rate; while the simulation stalls, wall time keeps the heartbeat going. So the clock moves by the
    larger of the two steps (a simulated step is capped at 1 s: a jump of that clock is no burst of streams)."""
    if last is None:
        return wall
    return clock + max(wall - last[0], min(sim - last[1], 1.0), 0.0)


def _open(endpoint: Endpoint, sysid: int, signing_key: bytes | None) -> Link | None:
    """The link of an endpoint; a payload link whose port is taken is left out (said in the log), the others
    must open."""
    try:
        return Link(endpoint, sysid, signing_key=signing_key)
    except OSError as exc:
        if endpoint.kind != "payload":
            raise
        log.error("payload link %s not opened: %s", endpoint.url, exc)
        return None


class MavlinkInterface:
    def __init__(
        self,
        vehicle: NewsSource,
        vehicle_id: int,
        endpoints: list[Endpoint],
        snapshot: Callable[[], Telemetry],
        params: ParamStore,
        signing_key: bytes | None = None,
        storage: Path | None = None,
        logs: LogFolder | None = None,
        param_defaults: list[float] | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.sysid = vehicle_id
        self.links = [link for e in endpoints if (link := _open(e, vehicle_id, signing_key)) is not None]
        self.snapshot = snapshot
        self._now = 0.0
        self._pending_text: list[tuple[int, str]] = []
        self.text_listeners: list[Callable[[int, str], None]] = []  # (MAV_SEVERITY, text) of every status text
        self._telemetry: Telemetry | None = None
        self._outage_until: float | None = None
        # the stream clock (docs/conventions.md, Clocks): advances by the larger of the wall and simulated steps
        self._stream_clock = 0.0
        self._last_clocks: tuple[float, float] | None = None  # (wall, simulated) at the previous poll
        port = Port(
            vehicle_id,
            vehicle,
            self.statustext,
            self._broadcast,
            self._latest_telemetry,
            lambda: self._now,
            self._link_outage,
            ftp=storage is not None,
        )
        self.commands = CommandService(port)
        self.mission = MissionService(port)
        self.offboard = OffboardService(port)
        self.params = ParamService(params, port)
        self.gcs = GcsLinkService(port)
        self.standard_modes = StandardModesService(port)
        self.follow = FollowTargetService(port)
        self.manual = ManualControlService(port)
        self.batteries = BatteryService(port)
        # Files (docs/logs.md): log download and MAVLink FTP over the vehicle's storage, when it has one
        files: list[Any] = []
        if logs is not None:
            files.append(LogService(logs, port))
        if storage is not None:
            defaults = param_defaults or [params.value(i) for i in range(len(params))]
            files.append(FtpService(storage, port, StoreParamFiles(params, defaults)))
        self.commands.register(m.MAV_CMD_DO_SET_MISSION_CURRENT, self.mission.command_set_current)
        self.commands.register(m.MAV_CMD_DO_LAND_START, self.mission.command_land_start)
        self.commands.register(m.MAV_CMD_INJECT_FAILURE, inject_failure)
        self.commands.register(m.MAV_CMD_DO_SET_STANDARD_MODE, set_standard_mode)
        self.commands.register_request(dialect.MAVLINK_MSG_ID_AVAILABLE_MODES, request_available_modes)
        self._polled = (
            self.commands,
            self.mission,
            self.offboard,
            self.gcs,
            self.params,
            self.standard_modes,
            self.follow,
            *files,
        )
        self._table: dict[str, Handler] = {}
        for service in (
            self.commands,
            self.mission,
            self.offboard,
            self.params,
            self.gcs,
            self.standard_modes,
            self.follow,
            self.manual,
            self.batteries,
            *files,
        ):
            for kind, handler in service.handlers().items():
                if kind in self._table:
                    raise ValueError(f"two services handle {kind}")
                self._table[kind] = handler

    def fileno(self) -> list[int]:
        return [fd for fd in (link.fileno() for link in self.links) if fd is not None]

    def statustext(self, text: str, severity: int = m.MAV_SEVERITY_INFO) -> None:
        log.info("STATUSTEXT %s", text)
        self._pending_text.append((severity, text[:50]))
        for listen in self.text_listeners:
            listen(severity, text)

    def _broadcast(self, send: Callable[[Any], None]) -> None:
        for link in self.links:
            send(link.mav)

    def _link_outage(self, seconds: float) -> None:
        if seconds <= 0:
            self._outage_until = None if self._outage_until is None else self._now
            return
        log.warning("MAVLink outage for %.1f s (injected)", seconds)
        self._outage_until = self._now + seconds

    def _silent(self, now: float) -> bool:
        """During an injected outage: read and drop everything, send nothing; the link-loss failsafes still run."""
        if self._outage_until is None:
            return False
        if now < self._outage_until:
            for link in self.links:
                for _ in link.receive():
                    pass
            self.gcs.poll(now)
            self.offboard.poll(now)
            self.follow.poll(now)
            return True
        self._outage_until = None
        self.statustext("MAVLink outage over", m.MAV_SEVERITY_INFO)
        return False

    def _latest_telemetry(self) -> Telemetry:
        return self._telemetry or self.snapshot()

    # --- one poll ----------------------------------------------------------------------------------------------

    def poll(self, now: float) -> None:
        self._now = now
        if self._silent(now):
            return
        for link in self.links:
            for msg in link.receive():
                if self._outage_until is not None:  # the rest of this read falls into the outage
                    continue
                try:
                    self._dispatch(link, msg)
                except Exception as exc:  # a bad message must never take the vehicle down
                    log.exception("error handling %s", msg.get_type())
                    self.statustext(f"error handling {msg.get_type()}: {exc}"[:50], m.MAV_SEVERITY_ERROR)
                self._forward(link, msg)
        if self._outage_until is not None:  # injected by a command just handled: its ACK was the last frame out
            return
        news = self.vehicle.take_news()
        for event in news.events:
            self.statustext(event)
        for severity, text in news.alerts:
            self.statustext(text, severity)
        self.mission.on_reached(news.reached)
        for service in self._polled:
            service.poll(now)
        ms = self.mission
        self._telemetry = t = self.snapshot()._replace(
            mission_seq=ms.current_seq(),
            mission_total=len(ms.items) if ms.items else 0xFFFF,
            mission_state=ms.state(),
            modes_seq=self.standard_modes.monitor_seq,
            batteries=tuple(self.batteries.batteries.values()),
        )
        texts, self._pending_text = self._pending_text, []
        clock = self._advance_stream_clock(now, t.time_boot_ms * 1e-3)
        for link in self.links:
            for severity, text in texts:
                link.mav.statustext_send(severity, text.encode())
            for stream in link.due(clock):
                stream.send(link.mav, t)

    def _advance_stream_clock(self, wall: float, sim: float) -> float:
        self._stream_clock = stream_clock(self._stream_clock, self._last_clocks, wall, sim)
        self._last_clocks = (wall, sim)
        return self._stream_clock

    def _dispatch(self, link: Link, msg: Any) -> None:
        handler = self._table.get(msg.get_type())
        if handler is None:
            return
        # Only traffic addressed to this vehicle (or broadcast) and its autopilot; HEARTBEAT has no target.
        if getattr(msg, "target_system", 0) not in (0, self.sysid) or getattr(msg, "target_component", 0) not in (0, 1):
            return
        handler(link, msg)

    def _forward(self, source: Link, msg: Any) -> None:
        """PX4's forwarding between MAVLink instances (mavlink_main.cpp ``Mavlink::forward_message``, every instance
        started with ``-f`` as in PX4 SITL), docs/px4-compatibility.md §6: a message for this vehicle alone (target
        system ours and target component 1) is kept; anything else (broadcasts, no target, other systems, other
        components) goes, as received, to every other link that has heard its target (PX4's component_was_seen:
        system 0 needs anyone heard there), never back to the link it came from. Heartbeats too (PX4's
        MAV_HB_FORW_EN default). Unlike PX4, a message whose source is this vehicle's autopilot (sysid, 1) is
        never forwarded nor remembered as heard: it can only be its own traffic coming back (a loop, or a fleet's
        shared ground-station port); this vehicle's other components (a smart battery on the payload link) are.
        With signing, only what the link accepts is forwarded: signed messages, and unsigned ones of the
        read-only list (link.UNSIGNED_ALLOWED)."""
        buf = bytes(msg.get_msgbuf())
        src = frame_source(buf)
        if src == (self.sysid, COMPID):
            return
        accepted = accepted_when_signing(msg)
        if source.signing and not accepted:
            return
        source.heard(*src)
        target = (getattr(msg, "target_system", 0), getattr(msg, "target_component", 0))
        if target == (self.sysid, COMPID):
            return
        for link in self.links:
            if link is not source and link.has_seen(*target) and (accepted or not link.signing):
                link.send_raw(buf)

    def close(self) -> None:
        for link in self.links:
            link.close()

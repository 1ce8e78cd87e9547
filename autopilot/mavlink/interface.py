"""The MAVLink vehicle interface: links, incoming-message dispatch, telemetry streams and status texts.

Everything runs on the autopilot's main thread. ``poll(now)`` is called from the control loop between steps, so
commands change the flight controller only between two control steps. Rates and link supervision are on wall
time; time fields carry simulated time (conventions: Clocks).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

from autopilot.common.geo import GeoPoint
from autopilot.common.modes import LandedState, Mode
from autopilot.flight_controller import FlightController
from autopilot.mavlink import commands
from autopilot.mavlink.link import Endpoint, Link
from autopilot.mavlink.mission_service import MissionService
from autopilot.mavlink.offboard_service import OffboardService
from autopilot.mavlink.params_service import ParamService
from autopilot.mavlink.streams import STREAMS
from autopilot.mavlink.telemetry import Telemetry
from autopilot.params import ParamStore

from pymavlink.dialects.v20 import common as m  # isort: skip

log = logging.getLogger("autopilot.mavlink")

FIRMWARE_VERSION = (0 << 24) | (1 << 16) | (0 << 8) | 255  # 0.1.0 official
# Claim only what is implemented (MAVSDK and QGC act on these bits).
CAPABILITIES = (
    m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | m.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | m.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | m.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | m.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | m.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | m.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
)
MISSION_MESSAGES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT",
                    "MISSION_REQUEST", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "MISSION_ACK")  # fmt: skip


class MavlinkInterface:
    def __init__(self, fc: FlightController, vehicle_id: int, endpoints: list[Endpoint],
                 snapshot: Callable[[], Telemetry], params: ParamStore | None = None,
                 signing_key: bytes | None = None) -> None:  # fmt: skip
        self.fc = fc
        self.params = ParamService(params if params is not None else ParamStore(fc))
        self.mission = MissionService()
        self.offboard = OffboardService()
        self.gcs_seen: float | None = None  # wall time of the last ground-station heartbeat
        self.gcs_lost = False
        self._now = 0.0
        self.sysid = vehicle_id
        self.links = [Link(e, vehicle_id, signing_key=signing_key) for e in endpoints]
        self.snapshot = snapshot
        self._pending_text: list[tuple[int, str]] = []
        self._telemetry: Telemetry | None = None
        self.after_ack: list[Callable[[], None]] = []  # replies that go out right after a command's ACK

    @property
    def home(self) -> GeoPoint:
        return self.fc.config.home

    def fileno(self) -> list[int]:
        return [fd for fd in (link.fileno() for link in self.links) if fd is not None]

    def statustext(self, text: str, severity: int = m.MAV_SEVERITY_INFO) -> None:
        log.info("STATUSTEXT %s", text)
        self._pending_text.append((severity, text[:50]))

    # --- one poll ----------------------------------------------------------------------------------------------

    def poll(self, now: float) -> None:
        self._now = now
        for link in self.links:
            for msg in link.receive():
                try:
                    self._dispatch(link, msg)
                except Exception as exc:  # a bad message must never take the vehicle down
                    log.exception("error handling %s", msg.get_type())
                    self.statustext(f"error handling {msg.get_type()}: {exc}"[:50], m.MAV_SEVERITY_ERROR)
        for event in self.fc.commander.events:
            self.statustext(event)
        self.fc.commander.events.clear()
        self.mission.poll(self, now)
        self.offboard.poll(self, now)
        self._supervise_gcs(now)
        ms = self.mission
        self._telemetry = t = self.snapshot()._replace(
            mission_seq=ms.current_seq(self), mission_total=len(ms.items) if ms.items else 0xFFFF,
            mission_state=ms.state(self))  # fmt: skip
        texts, self._pending_text = self._pending_text, []
        for link in self.links:
            for severity, text in texts:
                link.mav.statustext_send(severity, text.encode())
            for stream in link.due(now):
                stream.send(link.mav, t)
            self.params.poll(link)

    def _supervise_gcs(self, now: float) -> None:
        """GCS link loss (wall time, counted from the first ground-station heartbeat) → the configured action."""
        p = self.fc.commander.p
        if self.gcs_seen is None or p.gcs_loss_action == 0 or self.gcs_lost:
            return
        if now - self.gcs_seen > p.gcs_loss_timeout:
            self.gcs_lost = True
            action = {1: Mode.HOLD, 2: Mode.RTL, 3: Mode.LAND}.get(p.gcs_loss_action, Mode.RTL)
            if self.fc.armed and self.fc.commander.landed != LandedState.ON_GROUND:
                self.fc.set_mode(action)
                self.statustext(f"ground station lost for {p.gcs_loss_timeout:g} s: {action.name}",
                                m.MAV_SEVERITY_CRITICAL)  # fmt: skip
            else:
                self.statustext("ground station lost", m.MAV_SEVERITY_WARNING)

    def _dispatch(self, link: Link, msg) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.type == m.MAV_TYPE_GCS and (not link.signing or msg.get_signed()):
                self.gcs_seen = self._now
                if self.gcs_lost:
                    self.gcs_lost = False
                    self.statustext("ground station link regained")
            return
        # Every service below handles only traffic addressed to this vehicle (or broadcast) and its autopilot.
        if getattr(msg, "target_system", 0) not in (0, self.sysid) or getattr(msg, "target_component", 0) not in (0, 1):
            return
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            commands.handle(self, link, msg)
        elif kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            self.params.handle(self, link, msg)
        elif kind in MISSION_MESSAGES:
            self.mission.handle(self, link, msg, self._now)
        elif kind in ("SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_LOCAL_NED"):
            self.offboard.handle(self, link, msg, self._now)

    # --- on request ----------------------------------------------------------------------------------------------

    def send_stream(self, link: Link, msg_id: int) -> None:
        """Send one message of a stream after the pending COMMAND_ACK (PX4's order for REQUEST_MESSAGE)."""
        self.after_ack.append(lambda: STREAMS[msg_id].send(link.mav, self._telemetry or self.snapshot()))

    def send_autopilot_version(self, link: Link) -> None:
        def send() -> None:
            link.mav.autopilot_version_send(CAPABILITIES, FIRMWARE_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0,
                                            self.sysid)  # fmt: skip

        self.after_ack.append(send)

    def close(self) -> None:
        for link in self.links:
            link.close()


def telemetry_from(fc: FlightController, state_values: tuple[float, ...] | None) -> Telemetry:
    """The snapshot the streams send, from the flight controller and its last published controller state."""
    from autopilot.common.simlink.messages import Slots

    st = fc.state
    com = fc.commander
    nan3 = (math.nan, math.nan, math.nan)
    v = state_values
    if st is None:
        pos = vel = rates = (0.0, 0.0, 0.0)
        q = (1.0, 0.0, 0.0, 0.0)
    else:
        pos, vel, q, rates = st.position, st.velocity, st.q, st.rates
    af = fc.config.airframe
    thrust = (v[Slots.thrust] / af.max_collective_thrust) if v else 0.0
    return Telemetry(
        time_boot_ms=round(fc.time * 1000),
        position=pos, velocity=vel, q=q, rates=rates,
        armed=fc.armed, mode=fc.mode, landed=com.landed,
        armable=st is not None and not fc.failsafe and com.landed == com.landed.ON_GROUND,
        failsafe=fc.failsafe, home=fc.config.home,
        q_ref=tuple(v[Slots.q_ref]) if v else q, rate_ref=tuple(v[Slots.rate_ref]) if v else (0.0, 0.0, 0.0),
        thrust_normalized=thrust if math.isfinite(thrust) else 0.0,
        s=tuple(v[Slots.s]) if v else nan3, Ka=tuple(v[Slots.Ka]) if v else nan3,
        torque=tuple(v[Slots.torque]) if v else nan3, gibbs=tuple(v[Slots.gibbs]) if v else nan3,
        waypoint=fc.guidance.active, mission_count=len(fc.guidance.waypoints),
        mission_finished=fc.guidance.finished,
        battery_voltage=fc.battery.voltage, battery_current=fc.battery.current,
        battery_remaining=fc.battery.remaining, battery_used_mah=fc.battery.used_mah,
    )  # fmt: skip

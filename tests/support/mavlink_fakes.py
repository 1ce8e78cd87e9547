"""In-process doubles for testing one MAVLink service without sockets: a sender whose real pymavlink encoder writes
into a list, a client that encodes what a ground station would send, and a small vehicle implementing the port's
Vehicle operations with recorded calls."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import all as all_dialect

from autopilot.commander import MissionProgress, OffboardTarget
from autopilot.common.failures import Failure, Kind, Unit
from autopilot.common.fence import Geofence
from autopilot.common.geo import DEFAULT_HOME, GeoPoint
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import LandedState, Mode
from autopilot.control.guidance import Waypoint
from autopilot.control.sticks import Sticks
from autopilot.failsafe import Link
from autopilot.failure_params import FailureMagnitudes
from autopilot.flight_controller import FlightControllerConfig
from autopilot.mavlink.port import Port


def _parse(frames: list[bytes]) -> list[Any]:
    """Decoded with pymavlink's ``all`` dialect: an independent decoder of everything the vehicle sends, the
    messages beyond ``common`` (autopilot/mavlink/dialect.py) included."""
    parser = all_dialect.MAVLink(None)
    out = []
    for frame in frames:
        msgs = parser.parse_buffer(frame) or []
        out.extend(msgs)
    return out


class FakeSender:
    """A link whose encoder writes each frame into ``frames``; ``sent()`` decodes them again."""

    def __init__(self, sysid: int = 1, signing: bool = False) -> None:
        self.frames: list[bytes] = []
        self.mav = m.MAVLink(self, srcSystem=sysid, srcComponent=1)
        self.signing = signing
        self.intervals: dict[int, float] = {}

    def write(self, data: bytes) -> None:  # pymavlink's file interface
        self.frames.append(bytes(data))

    def set_interval(self, msg_id: int, interval_us: float) -> bool:
        self.intervals[msg_id] = interval_us
        return True

    def sent(self, kind: str | None = None) -> list[Any]:
        """Everything sent so far (or only messages of ``kind``), decoded, and forget it."""
        msgs, self.frames = _parse(self.frames), []
        return [x for x in msgs if kind is None or x.get_type() == kind]


class Client:
    """A ground station's encoder: ``client.send(\"command_long\", …)`` returns the message as the vehicle's parser
    delivers it (header, source ids and all)."""

    def __init__(self, sysid: int = 255, compid: int = 190) -> None:
        self.mav = m.MAVLink(None, srcSystem=sysid, srcComponent=compid)

    def msg(self, name: str, *args: Any) -> Any:
        encoded = getattr(self.mav, f"{name}_encode")(*args)
        (decoded,) = _parse([encoded.pack(self.mav)])
        return decoded

    def mission_item(
        self,
        seq: int,
        command: int = m.MAV_CMD_NAV_WAYPOINT,
        lat: float = 47.3977,
        lon: float = 8.5456,
        alt: float = 5.0,
        frame: int = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    ) -> Any:
        """A MISSION_ITEM_INT for vehicle 1: no hold, 0.5 m acceptance, yaw unchanged."""
        position = (round(lat * 1e7), round(lon * 1e7), alt)
        return self.msg("mission_item_int", 1, 1, seq, frame, command, 0, 1, 0, 0.5, 0, math.nan, *position, 0)


@dataclass
class FakeVehicle:
    """The port's Vehicle operations, on plain state, recording what the services asked for."""

    armed: bool = False
    mode: Mode = Mode.HOLD
    landed: LandedState = LandedState.ON_GROUND
    home: GeoPoint = DEFAULT_HOME
    here: tuple[float, float, float] = (0.0, 0.0, 0.0)
    acceptance_radius: float = 0.5  # m, NAV_ACC_RAD of the paper profile (autopilot/mission.py)
    allow: bool = True  # whether requests succeed
    calls: list[tuple[str, Any]] = field(default_factory=list)
    missions: list[tuple[tuple[Waypoint, ...], int, bool]] = field(default_factory=list)
    offboard: OffboardTarget | None = None
    progress: MissionProgress = field(default_factory=lambda: MissionProgress(False, False, None))
    available_modes: tuple[Mode, ...] = tuple(Mode)
    mission_ack_repeats: int = field(default_factory=lambda: FlightControllerConfig().mission_ack_repeats)

    def position(self) -> tuple[float, float, float]:
        return self.here

    def _answer(self, what: str, arg: Any = None) -> tuple[bool, str]:
        self.calls.append((what, arg))
        return (True, what) if self.allow else (False, f"{what} refused: test")

    def arm(self, force: bool = False) -> tuple[bool, str]:
        ok = self._answer("arm", force)
        self.armed = self.armed or ok[0]
        return ok

    def disarm(self, force: bool = False) -> tuple[bool, str]:
        ok = self._answer("disarm", force)
        self.armed = self.armed and not ok[0]
        return ok

    def set_mode(self, mode: Mode) -> tuple[bool, str]:
        ok = self._answer("set_mode", mode)
        if ok[0]:
            self.mode = mode
        return ok

    def set_takeoff_altitude(self, altitude: float) -> None:
        self.calls.append(("takeoff_altitude", altitude))

    def reposition(self, target: tuple[float, float, float], yaw: float) -> tuple[bool, str]:
        return self._answer("reposition", (target, None if math.isnan(yaw) else yaw))

    def set_cruise_speed(self, speed: float | None) -> None:
        self.calls.append(("cruise_speed", speed))

    def load_mission(self, waypoints: tuple[Waypoint, ...], current: int = 0, new: bool = True) -> None:
        self.missions.append((waypoints, current, new))

    def mission_progress(self) -> MissionProgress:
        return self.progress

    fences: list[Geofence] = field(default_factory=list)
    rally: list[tuple[tuple[float, float, float], ...]] = field(default_factory=list)

    def load_geofence(self, fence: Geofence) -> None:
        self.fences.append(fence)

    def load_rally_points(self, points: tuple[tuple[float, float, float], ...]) -> None:
        self.rally.append(points)

    def set_offboard(self, target: OffboardTarget | None) -> None:
        self.offboard = target

    silence: dict[Link, float | None] = field(default_factory=dict)  # what the services reported

    def report_link(self, link: Link, silence: float | None) -> None:
        self.silence[link] = silence

    def start_orbit(
        self, center: tuple[float, float] | None, z: float, radius: float, velocity: float, yaw_behaviour: float
    ) -> tuple[bool, str]:
        return self._answer("orbit", (center, z, radius, velocity, yaw_behaviour))

    targets: list[Any] = field(default_factory=list)

    def follow_target(self, position: tuple[float, float, float] | None, velocity: Any) -> None:
        self.targets.append((position, velocity))

    sticks: list[Sticks] = field(default_factory=list)  # every manual control input taken

    def set_manual_control(self, s: Sticks) -> bool:
        if self.allow:
            self.sticks.append(s)
        return self.allow

    failure_injection_enabled: bool = True
    failures: list[Failure] = field(default_factory=list)

    actuator_set: tuple[float, ...] = (math.nan,) * 6

    def set_actuators(self, values: tuple[float, ...]) -> None:
        self.actuator_set = tuple(old if math.isnan(new) else new for old, new in zip(self.actuator_set, values))

    def failure_magnitude(self, unit: Unit, kind: Kind) -> float | None:
        return FailureMagnitudes().of(unit, kind)

    def inject_failure(self, f: Failure) -> tuple[bool, str]:
        self.failures.append(f)
        return self._answer("inject_failure", f)

    in_force: bool = True  # what failures_in_force says (False: the simulator has not applied them yet)

    def failures_in_force(self) -> bool:
        return self.in_force


class Rig:
    """A port around a FakeVehicle, one FakeSender as every link, status texts collected, a settable clock."""

    def __init__(self, vehicle: FakeVehicle | None = None, telemetry: Any = None) -> None:
        self.vehicle = vehicle or FakeVehicle()
        self.link = FakeSender()
        self.texts: list[tuple[str, int]] = []
        self.clock = 0.0
        self.outages: list[float] = []
        self.port = Port(
            1,
            self.vehicle,
            lambda text, severity: self.texts.append((text, severity)),
            lambda send: send(self.link.mav),
            lambda: telemetry,
            lambda: self.clock,
            self.outages.append,
        )

    def said(self, fragment: str) -> bool:
        return any(fragment in text for text, _ in self.texts)

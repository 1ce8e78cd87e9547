"""What a MAVLink service may see and do: the narrow port between the services and the rest of the vehicle.

A service is built with a :class:`Port` and handed a :class:`Sender` with each message it handles. It never sees
the MavlinkInterface, the other services or the flight controller object itself, only the operations named by
:class:`Vehicle` (the flight controller implements them). Unit tests build a Port around a small fake vehicle and a
sender whose pymavlink encoder writes into a buffer, so each service is tested without sockets
(tests/unit/autopilot/mavlink/).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from autopilot.commander import MissionProgress, OffboardTarget
from autopilot.common.failures import Failure, Kind, Unit
from autopilot.common.fence import Geofence
from autopilot.common.geo import GeoPoint
from autopilot.common.linalg3 import Vec3
from autopilot.common.modes import LandedState, Mode
from autopilot.control.guidance import Waypoint
from autopilot.control.sticks import Sticks
from autopilot.failsafe import Link
from autopilot.mavlink.telemetry import Telemetry


class Sender(Protocol):
    """The link a message came from (and where its replies go)."""

    @property
    def mav(self) -> Any:
        """A pymavlink MAVLink encoder: each ``*_send`` method writes one frame to this peer."""
        ...

    @property
    def signing(self) -> bool:
        """MAVLink 2 signing is on: only signed messages may change the vehicle's state."""
        ...

    def set_interval(self, msg_id: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL for this link; False when there is no such stream."""
        ...


class Vehicle(Protocol):
    """The flight controller's operations open to the MAVLink services."""

    @property
    def armed(self) -> bool: ...

    @property
    def mode(self) -> Mode: ...

    @property
    def available_modes(self) -> tuple[Mode, ...]:
        """The modes it flies (AVAILABLE_MODES); a change bumps AVAILABLE_MODES_MONITOR's seq."""
        ...

    @property
    def landed(self) -> LandedState: ...

    @property
    def home(self) -> GeoPoint: ...

    def position(self) -> Vec3: ...

    @property
    def acceptance_radius(self) -> float: ...  # m, NAV_ACC_RAD: for mission items without one

    @property
    def mission_ack_repeats(self) -> int: ...  # MIS_ACK_RPT: extra copies of an upload's final MISSION_ACK

    def arm(self, force: bool = False) -> tuple[bool, str]: ...

    def disarm(self, force: bool = False) -> tuple[bool, str]: ...

    def set_mode(self, mode: Mode) -> tuple[bool, str]: ...

    def set_takeoff_altitude(self, altitude: float) -> None: ...

    def reposition(self, target: Vec3, yaw: float) -> tuple[bool, str]: ...

    def set_cruise_speed(self, speed: float | None) -> None: ...

    def load_mission(self, waypoints: tuple[Waypoint, ...], current: int = 0, new: bool = True) -> None: ...

    def mission_progress(self) -> MissionProgress: ...

    def load_geofence(self, fence: Geofence) -> None: ...

    def load_rally_points(self, points: tuple[Vec3, ...]) -> None: ...

    def set_offboard(self, target: OffboardTarget | None) -> None: ...

    def report_link(self, link: Link, silence: float | None) -> None:
        """Wall seconds since ``link`` was last heard (None: never); the vehicle's failsafe decides what it means."""
        ...

    def start_orbit(
        self, center: tuple[float, float] | None, z: float, radius: float, velocity: float, yaw_behaviour: float
    ) -> tuple[bool, str]: ...

    def follow_target(self, position: Vec3 | None, velocity: Vec3 | None) -> None: ...

    def set_manual_control(self, sticks: Sticks) -> bool: ...

    @property
    def failure_injection_enabled(self) -> bool: ...

    def failure_magnitude(self, unit: Unit, kind: Kind) -> float | None:
        """SYS_FAIL_{G,A}_*: the size of an IMU failure injected without one (None: the failure has none)."""
        ...

    def inject_failure(self, f: Failure) -> tuple[bool, str]: ...

    def failures_in_force(self) -> bool:
        """Every failure injected so far shows in the last sensor sample stepped (those the simulator applies
        reach the samples a step or two later)."""
        ...

    def set_actuators(self, values: tuple[float, ...]) -> None:
        """DO_SET_ACTUATOR's six checked values (NaN: unchanged), for the peripheral outputs (PWM_MAIN_FUNC 301-306)."""
        ...


Handler = Callable[[Sender, Any], None]  # (the link it came from, the decoded pymavlink message)


@dataclass(frozen=True)
class Port:
    """Everything a service may use besides the message in hand."""

    sysid: int
    vehicle: Vehicle
    statustext: Callable[[str, int], None]  # (text, MAV_SEVERITY): queued, sent on every link
    broadcast: Callable[[Callable[[Any], None]], None]  # run fn(mav) once per link (messages for every peer)
    telemetry: Callable[[], Telemetry]  # the newest snapshot, for messages sent on request
    now: Callable[[], float]  # wall time of the current poll, s (monotonic)
    link_outage: Callable[[float], None]  # drop all MAVLink traffic, in and out, for this many seconds (0: end it)
    ftp: bool = False  # MAVLink FTP is served (the vehicle has storage): AUTOPILOT_VERSION says so


class Service:
    """A microservice: :meth:`handlers` is its one table, a method per message type it takes (the interface merges
    the tables of every service and dispatches by it); :meth:`handle` dispatches one message by the same table."""

    def handlers(self) -> dict[str, Handler]:
        return {}

    def handle(self, link: Sender, msg: Any) -> None:
        handler = self.handlers().get(msg.get_type())
        if handler is not None:
            handler(link, msg)

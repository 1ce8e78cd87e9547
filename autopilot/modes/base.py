"""What every flight task shares: the setpoint it returns, the input it reads, the outbox it writes, its base class.

A task sees the vehicle only through :class:`TaskInput` (built by the commander each step) and its parameters only
through the ``config`` callable (the flight controller's one configuration, read afresh every step, so a parameter
set takes effect on the next step). It never sees the commander or another task: what it has to say (a status
text, a mission item reached, a speed limit, the mode to switch to) goes into its :class:`Outbox`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

from autopilot.common.airframe import Airframe
from autopilot.common.fence import Geofence
from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.modes import Mode
from autopilot.common.rotations import Quat
from autopilot.control.envelope import EnvelopeParams
from autopilot.control.follow import FollowParams, TargetEstimate
from autopilot.control.guidance import WaypointGuidance
from autopilot.control.orbit import OrbitParams
from autopilot.control.sticks import StickParams, Sticks


@dataclass(frozen=True)
class OffboardTarget:
    """The newest valid offboard setpoint (already checked and normalised by the MAVLink side)."""

    attitude: Quat | None = None  # attitude target; None with ``rates``: follow the rates from where it is
    rates: Vec3 = ZERO3  # body-rate feed-forward, rad/s
    thrust: float | None = None  # normalised collective, 1.0 = 4 × rotor maximum
    position: Vec3 | None = None  # SET_POSITION_TARGET_LOCAL_NED (NED, m)
    velocity: Vec3 = ZERO3
    yaw: float | None = None
    yaw_rate: float | None = None  # rad/s with ``yaw`` None: the yaw setpoint turns at this rate (controller clock)
    body: bool = False  # velocity (and an offset position) in the frame turned by the yaw on first use (BODY_NED)
    offset: bool = False  # position relative to the vehicle's position on first use (LOCAL/BODY_OFFSET_NED)


@dataclass(frozen=True)
class Setpoint:
    position: Vec3
    velocity: Vec3
    yaw: float
    idle: bool = False  # armed on the ground: minimum rotor speed, no control
    offboard: OffboardTarget | None = None  # attitude offboard: bypasses the position loop
    mode_changed: bool = False  # the mode switched since the last setpoint: restart the attitude reference
    speed_limit: float | None = None  # a mission item asked for this horizontal speed limit, m/s
    acceleration: Vec3 = ZERO3  # NED feed-forward, m/s² (orbit: centripetal; altitude mode: the stick tilt)
    leg_start: Vec3 | None = None  # start of the straight leg to ``position`` (PX4's envelope keeps to the line)
    # fraction of the horizontal speed limit kept up to ``position``: a fly-through waypoint the next leg leaves in
    # (nearly) the same direction is passed at speed, as PX4's trajectory does (0: slow down into it)
    through: float = 0.0
    takeoff: bool = False  # a mission's take-off item: PX4's take-off climb rate (MPC_TKO_SPEED)
    # no horizontal position (PX4's Descend): position and velocity setpoints are the state's horizontally, so the
    # loop adds no horizontal correction and the vehicle stays level instead of chasing a drifting estimate
    level: bool = False


class TaskInput(NamedTuple):
    """The vehicle as a task sees it, one step."""

    position: Vec3  # NED, m
    velocity: Vec3
    yaw: float
    ground_z: float  # NED z of the take-off point
    airborne: bool  # the land detector saw it leave the ground
    on_ground: bool  # the land detector's state is ON_GROUND
    position_valid: bool  # the horizontal position may be steered by
    sticks: Sticks | None = None  # the newest manual control input while present
    offboard: OffboardTarget | None = None  # the newest offboard setpoint while the stream is fresh
    target: TargetEstimate | None = None  # the FOLLOW_TARGET estimate; None: no (or a lost) target
    rally_points: tuple[Vec3, ...] = ()  # NED
    fence: Geofence = Geofence()  # the uploaded geofence (a return's path keeps to it)

    def at(self, position: Vec3, yaw: float) -> TaskInput:
        """The same input with the position and yaw a switch hands to the next task."""
        return self._replace(position=position, yaw=yaw)


class ModeParams(Protocol):
    """The commander parameters tasks read (CommanderParams has them)."""

    @property
    def takeoff_altitude(self) -> float: ...
    @property
    def rtl_altitude(self) -> float: ...
    @property
    def rtl_type(self) -> int: ...
    @property
    def land_speed(self) -> float: ...
    @property
    def reached_altitude(self) -> float: ...
    @property
    def reached_radius(self) -> float: ...
    @property
    def orbit(self) -> OrbitParams: ...
    @property
    def follow(self) -> FollowParams: ...
    @property
    def sticks(self) -> StickParams: ...


class Config(Protocol):
    """The slice of the flight controller's configuration tasks read (FlightControllerConfig has it)."""

    @property
    def commander(self) -> ModeParams: ...
    @property
    def envelope(self) -> EnvelopeParams | None: ...
    @property
    def airframe(self) -> Airframe: ...


@dataclass
class Outbox:
    """What tasks have to say, collected by the commander after each update."""

    events: list[str] = field(default_factory=list)  # status texts (MAV_SEVERITY_INFO)
    reached: list[int] = field(default_factory=list)  # mission items completed
    speed_request: float | None = None  # a mission's DO_CHANGE_SPEED, for the next Setpoint
    switch: tuple[Mode, TaskInput] | None = None  # the mode to switch to, and the input it starts from
    disarm: bool | None = None  # a mission's COMPONENT_ARM_DISARM item asks to disarm (True: forced)
    actuators: tuple[float, ...] = ()  # a mission's DO_SET_ACTUATOR values (NaN: unchanged)


@dataclass(frozen=True)
class TaskContext:
    """What every task is built with."""

    config: Callable[[], Config]  # the flight controller's configuration in force
    out: Outbox
    guidance: WaypointGuidance  # the mission (MISSION flies it; the flight controller reports its progress)


class Task:
    """One flight mode: :meth:`activate` on entry, :meth:`update` every step while it is the active mode."""

    @property
    def landing(self) -> bool:
        """Descending to land (the land detector reports LANDING)."""
        return False

    def __init__(self, ctx: TaskContext) -> None:
        self.config = ctx.config
        self.out = ctx.out
        self.anchor: Vec3 = ZERO3  # the position captured on entry (or on arming)
        self.yaw = 0.0  # the yaw setpoint

    def capture(self, position: Vec3, yaw: float) -> None:
        self.anchor = position
        self.yaw = yaw

    def activate(self, v: TaskInput) -> None:
        self.capture(v.position, v.yaw)

    def update(self, t: float, dt: float, v: TaskInput) -> Setpoint:
        """The setpoint for this step; ``dt`` is the time since the previous update of this activation (0 on the
        first), computed once by the commander."""
        raise NotImplementedError

    def touchdown(self) -> None:
        """The land detector says landed, after flying, while this task is active."""

    def hold(self) -> Setpoint:
        return Setpoint(self.anchor, ZERO3, self.yaw)

"""Vehicle state machine: arming, the landed state, auto-disarm and switching between flight tasks, on simulated time.

It decides *which* task flies; the task (autopilot/modes/, one module and one registry row per mode) decides where,
the flight controller's loops how. autopilot/checks.py says whether a mode may be entered; autopilot/failsafe.py
decides every failsafe, applied through :meth:`Commander.set_mode`. Refusals return a reason a ground station can
show; what happened for it collects in one :class:`News` (:meth:`Commander.take_news`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import NamedTuple, Protocol, TypeVar

from autopilot.checks import VehicleFacts, mode_refusal
from autopilot.common.compiled import python_class
from autopilot.common.fence import Geofence
from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.modes import LandedState, Mode
from autopilot.control.follow import FollowParams, TargetEstimate
from autopilot.control.guidance import Waypoint, WaypointGuidance
from autopilot.control.orbit import OrbitParams
from autopilot.control.sticks import StickParams, Sticks
from autopilot.land_detector import LandDetector, Landing
from autopilot.manual_signal import ManualSignal
from autopilot.modes.base import Config, OffboardTarget, Outbox, Setpoint, Task, TaskContext, TaskInput
from autopilot.modes.hold import HoldTask
from autopilot.modes.mission import MissionProgress, MissionTask
from autopilot.modes.registry import MODES, spec
from autopilot.paramspec import px4

SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_INFO = 2, 4, 6  # MAV_SEVERITY
T = TypeVar("T", bound=Task)
MAX_TASK_DT = 0.1  # s: a task integrates over at most this, whatever the gap since its last update


@python_class
@dataclass(frozen=True)
class CommanderParams:
    takeoff_altitude: float = px4(2.5, "MIS_TAKEOFF_ALT", 0.5, 100.0, "m", "take-off altitude above the take-off point")
    rtl_altitude: float = px4(10.0, "RTL_RETURN_ALT", 1.0, 150.0, "m", "RTL return altitude above home")
    rtl_type: int = px4(0, "RTL_TYPE", 0, 6, "", "RTL to: 1, 5 a rally point (home without); else home or closer rally")
    land_speed: float = px4(0.7, "MPC_LAND_SPEED", 0.1, 3.0, "m/s", "landing descent speed")
    disarm_after_land: float = px4(2.0, "COM_DISARM_LAND", 0.0, 20.0, "s", "time on the ground before auto-disarm")
    landed_altitude: float = 0.1  # m above the take-off point counted as on the ground
    landed_speed: float = 0.25  # m/s
    landed_time: float = 0.5  # s both must hold before "landed"
    reached_altitude: float = 0.2  # m: take-off and RTL climb are done within this
    reached_radius: float = 0.5  # m: RTL is over home within this
    orbit: OrbitParams = field(default_factory=OrbitParams)  # MC_ORBIT_*
    follow: FollowParams = field(default_factory=FollowParams)  # FLW_TGT_*
    rc_loss_timeout: float = px4(0.5, "COM_RC_LOSS_T", 0.0, 35.0, "s", "simulated time without stick input to lose it")
    rc_loss_action: int = px4(2, "NAV_RCL_ACT", 0, 3, "", "manual control loss action: 0 warn, 1 hold, 2 RTL, 3 land")
    rc_in_mode: int = px4(
        1,
        "COM_RC_IN_MODE",
        0,
        4,
        "",
        "0 RC, 1 MAVLink (PX4 SITL's rcS), 2/3 RC or MAVLink, 4 none",
        modelled="MAVLink only",
    )
    sticks: StickParams = field(default_factory=StickParams)  # the manual modes' stick law (MPC_* parameters)


class CommanderConfig(Config, Protocol):
    """The slice of the flight controller's configuration the commander and its tasks read."""

    @property
    def commander(self) -> CommanderParams: ...


class News(NamedTuple):
    """What happened since the last :meth:`Commander.take_news`, for the ground station."""

    events: tuple[str, ...] = ()  # status texts (MAV_SEVERITY_INFO)
    reached: tuple[int, ...] = ()  # mission items completed (MISSION_ITEM_REACHED)
    alerts: tuple[tuple[int, str], ...] = ()  # (MAV_SEVERITY, text): failures, failsafes, refusals


class Commander:
    def __init__(self, config: Callable[[], CommanderConfig], guidance: WaypointGuidance) -> None:
        self.config = config
        self.guidance = guidance
        self.armed = False
        self.mode = Mode.HOLD
        self.landed = LandedState.ON_GROUND
        self.out = Outbox()  # what the tasks said, with the commander's own events, until taken
        self.tasks: dict[Mode, Task] = {m: s.task(TaskContext(config, self.out, guidance)) for m, s in MODES.items()}
        self._alerts: list[tuple[int, str]] = []  # News.alerts, until taken
        self._mode_changed = False  # set on every switch, reported by the next Setpoint
        self._task_t: float | None = None  # controller time of the active task's last update (None: not yet)
        self.ground_z = 0.0  # NED z of the take-off point (where the vehicle was armed)
        self.rally_points: tuple[Vec3, ...] = ()  # NED, from a rally upload
        self.fence = Geofence()  # the uploaded geofence, for the tasks (the failsafes enforce it)
        # inputs the tasks read: an offboard setpoint stream, a follow target, manual control sticks
        self.offboard: OffboardTarget | None = None  # set while a fresh setpoint stream exists
        self.target: TargetEstimate | None = None  # the FOLLOW_TARGET estimate; None: no (or a lost) target
        self.manual = ManualSignal()
        self.position_valid = True  # the horizontal position estimate may be steered by (Failsafes.position_valid)
        self.detector = LandDetector()
        self._touched_down = False  # landed after flying, not disarmed yet: PX4 disarms after COM_DISARM_LAND
        self._t = 0.0  # controller time of the last setpoint
        self._position: Vec3 = ZERO3  # vehicle position at the last setpoint
        self._velocity: Vec3 = ZERO3
        self._armed_at: float | None = None  # controller time of arming (COM_DISARM_PRFLT)

    @property
    def p(self) -> CommanderParams:
        return self.config().commander

    @property
    def airborne(self) -> bool:
        return self.detector.airborne

    @property
    def task(self) -> Task:
        return self.tasks[self.mode]

    def task_of(self, cls: type[T]) -> T:
        """The task of class ``cls`` (one instance of each lives as long as the commander)."""
        return next(t for t in self.tasks.values() if isinstance(t, cls))

    def mission_progress(self) -> MissionProgress:
        mission = self.task_of(MissionTask)
        return MissionProgress(mission.started, self.guidance.finished, mission.next_seq())

    def report(self, text: str, severity: int = SEVERITY_WARNING) -> None:
        """Tell the ground station something that went wrong (a failure, a failsafe), with its MAV_SEVERITY."""
        self._alerts.append((severity, text))

    def take_news(self) -> News:
        """Everything that happened since the last call (events, reached items, alerts), handed over once."""
        news = News(tuple(self.out.events), tuple(self.out.reached), tuple(self._alerts))
        self.out.events.clear()
        self.out.reached.clear()
        self._alerts.clear()
        return news if news != _NO_NEWS else _NO_NEWS

    def load_mission(
        self, waypoints: tuple[Waypoint, ...], index: int, new: bool, position: Vec3 | None, yaw: float
    ) -> None:
        """A new mission or current item (``new``: an upload or a clear); MISSION holds if it is now empty."""
        self.task_of(MissionTask).load(waypoints, index, new, self.mode is Mode.MISSION)
        if self.mode is Mode.MISSION and position is not None:
            if waypoints:
                self.task.capture(position, yaw)
            else:
                self.set_mode(Mode.HOLD, position, yaw)

    def arm(self, position: Vec3, yaw: float) -> tuple[bool, str]:
        """Arm here (the flight controller has run the arming checks, autopilot/checks.py)."""
        if self.armed:
            return True, "already armed"
        self.armed = True
        self._armed_at = self._t
        self._touched_down = False
        self.ground_z = position[2]
        self.task.capture(position, yaw)
        self.detector.reset()
        self.out.events.append("armed")
        return True, "armed"

    def disarm(self, force: bool = False, why: str = "disarmed") -> tuple[bool, str]:
        if not self.armed:
            return True, "already disarmed"
        if not force and self.landed is not LandedState.ON_GROUND:
            return False, "disarming refused: in the air (use force to kill the motors)"
        self.armed = False
        self.mode = Mode.HOLD
        self.out.events.append(why)
        return True, "disarmed"

    def facts(self) -> VehicleFacts:
        """The commander's part of the checks' view (the flight controller adds its own)."""
        return VehicleFacts(
            self.landed,
            self.armed and self.airborne,
            self.position_valid,
            self.manual.present,
            bool(self.guidance.waypoints),
            self.offboard is not None,
        )

    def set_mode(self, mode: Mode, position: Vec3, yaw: float) -> tuple[bool, str]:
        return self._enter(mode, self._input(position, yaw))

    def _enter(self, mode: Mode, v: TaskInput) -> tuple[bool, str]:
        """Switch to ``mode`` if its requirements are met (the registry's row), its task starting from ``v``."""
        why = mode_refusal(mode, spec(mode).requires, self.facts())
        if why is not None:
            return False, why
        if mode is self.mode:
            return True, f"already in {mode.name}"
        self._switch(mode, v)
        return True, f"mode {mode.name}"

    def _switch(self, mode: Mode, v: TaskInput) -> None:
        self.mode = mode
        self._mode_changed = True
        self._task_t = None
        self.task.activate(v)

    def reposition(self, target: Vec3 | None, yaw: float) -> tuple[bool, str]:
        """Fly to ``target`` and hold there (DO_REPOSITION; None: a new HOLD here); armed and airborne only."""
        if not self.armed or not self.airborne:
            return False, "reposition refused: not flying"
        if self.mode is not Mode.HOLD or target is None:
            self._switch(Mode.HOLD, self._input(self._position, self.task.yaw))
        if target is not None:
            self.task_of(HoldTask).reposition(target, yaw, self._position)
        return True, "repositioning"

    def manual_input(self, sticks: Sticks, t: float) -> bool:
        """The newest valid stick input (MANUAL_CONTROL) at simulated time ``t`` (autopilot/manual_signal.py)."""
        ok, regained = self.manual.take(sticks, t, self.p.rc_in_mode)
        if regained:
            self.out.events.append(regained)
        return ok

    def watch_manual(self, t: float) -> bool:
        """PX4's manual control signal: True on the step it is lost (COM_RC_LOSS_T; the failsafe acts on it)."""
        lost = self.manual.watch(t, self.p.rc_loss_timeout)
        if lost:
            self._alerts.append((SEVERITY_CRITICAL, "Manual control lost"))
        return lost

    def _input(self, position: Vec3, yaw: float, velocity: Vec3 | None = None) -> TaskInput:
        return TaskInput(
            position,
            self._velocity if velocity is None else velocity,
            yaw,
            self.ground_z,
            self.airborne,
            self.landed is LandedState.ON_GROUND,
            self.position_valid,
            self.manual.sticks if self.manual.present else None,
            self.offboard,
            self.target,
            self.rally_points,
            self.fence,
        )

    def setpoint(self, t: float, position: Vec3, velocity: Vec3, yaw: float) -> Setpoint:
        """The position-loop setpoint for this step; also advances the land detector and the active task."""
        self._t, self._position, self._velocity = t, position, velocity
        self._update_landed(t, self.ground_z - position[2], velocity)
        self._preflight_disarm(t)
        if not self.armed:
            return Setpoint(position, ZERO3, yaw, idle=True)
        v = self._input(position, yaw, velocity)
        sp = self._update_task(t, v)
        switch, self.out.switch = self.out.switch, None
        if switch is not None and self._enter(*switch)[0]:  # the task hands over (where, and its yaw setpoint)
            sp = self._update_task(t, v)
            self.out.switch = None  # one switch per step
        if self._mode_changed or self.out.speed_request is not None:
            sp = replace(sp, mode_changed=self._mode_changed, speed_limit=self.out.speed_request)
            self._mode_changed = False
            self.out.speed_request = None
        return sp

    def _update_task(self, t: float, v: TaskInput) -> Setpoint:
        """One update of the active task, with the time since its previous one (0 on its first)."""
        dt = 0.0 if self._task_t is None else min(max(t - self._task_t, 0.0), MAX_TASK_DT)
        self._task_t = t
        return self.task.update(t, dt, v)

    def _preflight_disarm(self, t: float) -> None:
        """PX4's COM_DISARM_PRFLT: armed on the ground and no take-off within that time → disarm."""
        e = self.config().envelope
        if e is None or e.disarm_preflight <= 0 or not self.armed or self._armed_at is None:
            return
        if self.airborne or self._touched_down or self.mode is Mode.TAKEOFF:
            self._armed_at = None  # it took off (or is taking off): landing has its own disarm
            return
        if t - self._armed_at >= e.disarm_preflight:
            self._armed_at = None
            self.disarm(force=True, why="disarmed: no take-off (COM_DISARM_PRFLT)")

    def _update_landed(self, t: float, height: float, velocity: Vec3) -> None:
        p, det = self.p, self.detector
        landing = det.update(t, height, velocity, self.position_valid, p.landed_altitude, p.landed_speed, p.landed_time)
        if landing is Landing.FLYING:
            if self.armed and det.airborne and det.since is None:
                takeoff = LandedState.TAKEOFF if self.mode is Mode.TAKEOFF else LandedState.IN_AIR
                self.landed = LandedState.LANDING if self.task.landing else takeoff
            return
        if landing is Landing.TOUCHDOWN and self.armed:
            self.out.events.append("landed")
            self._touched_down = True
            self.task.touchdown()
        self.landed = LandedState.ON_GROUND
        if self.armed and self._touched_down and det.ground_time(t) >= p.landed_time + p.disarm_after_land:
            # whatever the mode (a GCS may switch to HOLD on the ground): PX4's COM_DISARM_LAND
            self._touched_down = False
            self.disarm(force=True, why="disarmed after landing")


_NO_NEWS = News()

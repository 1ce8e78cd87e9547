"""Every failsafe, decided in one place, PX4's way (commander/failsafe/failsafe.cpp): from one view of the vehicle
each step, one action.

The checks: the position (GPS lost past the dead-reckoning time), the battery levels, the attitude (FD_FAIL_*),
a lost IMU, the geofence (GF_ACTION), the manual control signal (NAV_RCL_ACT), the ground-station link
(NAV_DLL_ACT) and the offboard setpoint stream (COM_OF_LOSS_T). Each is stateful (it must hold for PX4's delay
before it acts, and reacts once per event); each returns its reports, and the step's action is the most severe of
the modes they ask for. The MAVLink services only report what they saw (the time since the last ground-station
heartbeat, since the last offboard setpoint); the flight controller applies the action through the commander.
One mapper per ``*_ACT`` parameter turns its PX4 value into a mode. docs/px4-compatibility.md §9 and §10 table
every failure, its reaction and the parameter (with PX4 SITL's default) that selects it.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol

from autopilot import geofence as gf
from autopilot.commander import SEVERITY_CRITICAL, SEVERITY_INFO, SEVERITY_WARNING, CommanderParams
from autopilot.common.compiled import python_class
from autopilot.common.fence import Geofence
from autopilot.common.fence_path import segment_clear
from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.modes import LandedState, Mode
from autopilot.control.guidance import LAND, WAYPOINT, Waypoint
from autopilot.geofence import GeofenceParams, breach, clearance, in_margin
from autopilot.modes.registry import spec
from autopilot.paramspec import circuit_breaker, px4, scaled

# COM_LOW_BAT_ACT (PX4 numbering)
LOW_BAT_WARN, LOW_BAT_LAND, LOW_BAT_RETURN_THEN_LAND = 0, 2, 3
TERMINATE = "terminate"  # flight termination: motors off, the vehicle falls (PX4's lockdown)


@python_class
@dataclass(frozen=True)
class FailsafeParams:
    """PX4 SITL's values after boot (its posix rcS sets SYS_FAILURE_EN 1 and COM_LOW_BAT_ACT 3; the parameter
    reference's defaults are 0 and 0)."""

    failure_injection: bool = px4(True, "SYS_FAILURE_EN", doc="allow MAV_CMD_INJECT_FAILURE")
    bat_low: float = px4(0.15, "BAT_LOW_THR", 0.0, 0.5, "", "low battery level, remaining charge (0..1)")
    bat_critical: float = px4(0.07, "BAT_CRIT_THR", 0.0, 0.5, "", "critical battery level (0..1)")
    bat_emergency: float = px4(0.05, "BAT_EMERGEN_THR", 0.0, 0.5, "", "emergency battery level (0..1)")
    low_battery_action: int = px4(
        LOW_BAT_RETURN_THEN_LAND, "COM_LOW_BAT_ACT", 0, 3, "", "0 warn, 2 land, 3 RTL at critical, land at emergency"
    )
    # seconds here, µs on the wire
    position_loss_delay: float = px4(
        5.0,
        "EKF2_NOAID_TOUT",
        500_000,
        60_000_000,
        "us",
        "dead reckoning before the position is lost",
        conv=scaled(1e6),
    )
    flight_termination: bool = px4(
        False,
        "CBRK_FLIGHTTERM",
        0,
        999_999,
        "",
        "121212: attitude failure only warns; else it terminates",
        conv=circuit_breaker(121212),
    )
    fd_roll: float = px4(60.0, "FD_FAIL_R", 0.0, 180.0, "deg", "roll that is a loss of control")
    fd_pitch: float = px4(60.0, "FD_FAIL_P", 0.0, 180.0, "deg", "pitch that is a loss of control")
    fd_roll_time: float = px4(0.3, "FD_FAIL_R_TTRI", 0.02, 5.0, "s", "time beyond FD_FAIL_R before it counts")
    fd_pitch_time: float = px4(0.3, "FD_FAIL_P_TTRI", 0.02, 5.0, "s", "time beyond FD_FAIL_P before it counts")
    offboard_loss_timeout: float = px4(
        1.0, "COM_OF_LOSS_T", 0.1, 60.0, "s", "wall time without offboard setpoints before HOLD"
    )
    gcs_loss_timeout: float = px4(
        10.0, "COM_DL_LOSS_T", 1.0, 300.0, "s", "wall time without a ground-station heartbeat before the failsafe"
    )
    gcs_loss_action: int = px4(2, "NAV_DLL_ACT", 0, 3, "", "ground-station loss action: 0 off, 1 hold, 2 RTL, 3 land")
    action_delay: float = px4(
        5.0,
        "COM_FAIL_ACT_T",
        0.0,
        25.0,
        "s",
        "a geofence Return or Land first holds this long (a mode switch meanwhile cancels it)",
        modelled="the geofence's actions only",
    )


class FailsafeConfig(Protocol):
    """The slice of the flight controller's configuration the failsafes read."""

    @property
    def failsafe(self) -> FailsafeParams: ...
    @property
    def geofence(self) -> GeofenceParams: ...
    @property
    def commander(self) -> CommanderParams: ...


Action = Mode | str | None  # a mode to switch to, TERMINATE, or None (a report only)


class Reaction(NamedTuple):
    mode: Action
    text: str  # "" for a silent switch
    severity: int


class Link(enum.Enum):
    """The streams whose silence is a failsafe; the MAVLink services report the time since each was last seen."""

    GCS = enum.auto()  # ground-station heartbeats
    OFFBOARD = enum.auto()  # offboard setpoints


class VehicleView(NamedTuple):
    """What the checks look at, each step."""

    t: float  # simulated time, s
    armed: bool
    airborne: bool  # above the take-off point by the airborne altitude
    mode: Mode
    gps_healthy: bool
    battery_remaining: float  # 0..1, as reported
    roll: float  # rad
    pitch: float  # rad
    position: Vec3 = ZERO3  # NED, home at the origin
    landed: LandedState = LandedState.ON_GROUND
    flying: bool = False  # the land detector saw it leave the ground since arming
    manual_present: bool = False  # the manual control signal is present
    manual_lost: bool = False  # the manual control signal was lost on this step
    lost_imu: str = ""  # the IMU sensors that failed on this step ("gyro and accel")
    silence: tuple[tuple[Link, float | None], ...] = ()  # (link, wall s since last seen; None: never seen)
    repositioning: bool = False  # HOLD flying to a DO_REPOSITION target


class Decision(NamedTuple):
    reports: tuple[Reaction, ...]  # every text to report, in order
    action: Action  # the most severe mode asked for (None: stay)
    offboard_lost: bool  # the offboard stream timed out: its target no longer counts
    hold_here: bool = False  # a Hold asked for must hold the current position, even when already holding


REARM_DISTANCE = 2.0  # m back inside before a new breach counts (the vehicle holding at the line would re-trigger)
QUIET = Decision((), None, False)  # most steps: nothing to report, nothing to do


# how severe each action is, PX4's order (failsafe_action_t: fallback < hold < RTL < land < terminate)
_RANK: dict[Action, int] = {None: 0, Mode.ALTCTL: 1, Mode.HOLD: 2, Mode.RTL: 3, Mode.LAND: 4, TERMINATE: 5}
_VERB = {Mode.HOLD: "holding", Mode.RTL: "returning", Mode.LAND: "landing", TERMINATE: "terminating"}


_DLL_OR_RCL_ACT = {1: Mode.HOLD, 2: Mode.RTL, 3: Mode.LAND}


def from_nav_dll_or_rcl_act(value: int) -> Mode | None:
    """NAV_DLL_ACT and NAV_RCL_ACT (PX4's numbering): 0 off (warn), 1 hold, 2 RTL, 3 land."""
    return _DLL_OR_RCL_ACT.get(value)


def from_gf_action(value: int) -> Action:
    """GF_ACTION: 0 none, 1 warning, 2 hold, 3 return, 4 terminate, 5 land."""
    actions: dict[int, Action] = {
        gf.GF_HOLD: Mode.HOLD,
        gf.GF_RETURN: Mode.RTL,
        gf.GF_TERMINATE: TERMINATE,
        gf.GF_LAND: Mode.LAND,
    }
    return actions.get(value)


def from_low_bat_act(value: int, level: int) -> Mode | None:
    """COM_LOW_BAT_ACT at battery ``level`` (1 low, 2 critical, 3 emergency): 2 land at critical, 3 RTL at
    critical and land at emergency; 0 (and low) warn only."""
    if value == LOW_BAT_LAND and level >= 2:
        return Mode.LAND
    if value == LOW_BAT_RETURN_THEN_LAND and level >= 2:
        return Mode.LAND if level == 3 else Mode.RTL
    return None


def _redundant(action: Action, mode: Mode) -> bool:
    """Already there, or landing when a return is asked (PX4 turns RTL into a warning while landing)."""
    return action is mode or (action is Mode.RTL and mode is Mode.LAND)


_BATTERY_LEVELS = ("low", "critical", "emergency")


class FenceCheck:
    """GF_ACTION on the uploaded fence and PX4's home cylinder: once on the step the vehicle leaves them, and again
    after it came back inside (navigator/geofence.cpp, commander's reaction); GF_CONT_ACTION likewise on entering
    the contingency margin (GF_CONT_H_MARGIN), so a return that starts inside it may fly out."""

    def __init__(self, params: Callable[[], GeofenceParams], delay: Callable[[], float] = lambda: 0.0) -> None:
        self.params = params
        self.delay = delay  # COM_FAIL_ACT_T, s
        self.pending: tuple[Action, str, float] | None = None  # a delayed action, its text and when it is due
        self.fence = Geofence()
        self.breached = False
        self.in_margin = False  # inside the contingency margin (acted on once per entry)
        self.hold_here = False  # this step's breach asks for a Hold at the vehicle's position

    def outside(self, position: Vec3) -> str | None:
        """Why the position is outside while GF_ACTION enforces the fence (the arming check), else None."""
        p = self.params()
        return None if p.action == gf.GF_NONE else breach(self.fence, p, position)

    def allows(self, target: Vec3) -> bool:
        """Whether a reposition target may be flown to (PX4 navigator's geofence_allows_position): with GF_ACTION
        hold or stronger, a target outside the fence or the home cylinder is not."""
        p = self.params()
        if p.cont_action != gf.GF_WARN and in_margin(self.fence, p, target) is not None:
            return False  # the contingency margin refuses a target in it too
        return p.action in (gf.GF_NONE, gf.GF_WARN) or breach(self.fence, p, target) is None

    def margin(self, position: Vec3) -> str | None:
        """Why the position is inside the contingency margin (the arming check), else None."""
        return in_margin(self.fence, self.params(), position)

    def mission_outside(self, waypoints: tuple[Waypoint, ...], start: Vec3) -> str | None:
        """Why a mission flown from ``start`` would leave the fence while GF_ACTION enforces it (a waypoint
        outside, or a leg through an exclusion area or out of an inclusion one), else None (PX4's feasibility
        check)."""
        p = self.params()
        if p.action == gf.GF_NONE:
            return None
        prev = start
        for i, wp in enumerate(waypoints):
            if wp.kind not in (WAYPOINT, LAND) or not all(math.isfinite(x) for x in wp.position):
                continue
            if breach(self.fence, p, wp.position) is not None:
                return f"mission item {wp.seq if wp.seq >= 0 else i} outside the geofence"
            if in_margin(self.fence, p, wp.position) is not None:
                return f"mission item {wp.seq if wp.seq >= 0 else i} in the geofence's contingency margin"
            if not segment_clear(self.fence, (prev[0], prev[1]), (wp.position[0], wp.position[1])):
                return f"mission leg to item {wp.seq if wp.seq >= 0 else i} crosses the geofence"
            prev = wp.position
        return None

    def update(
        self, armed: bool, mode: Mode, position: Vec3, repositioning: bool = False, t: float = 0.0
    ) -> list[Reaction]:
        """The reactions to this step's ``position`` at time ``t``; ``repositioning``: a Hold flying to a
        reposition target. A Return or Land waits COM_FAIL_ACT_T in Hold first (PX4's failsafe framework); the
        pilot leaving that Hold, or disarming, cancels it."""
        out = self._due(armed, mode, t)
        return out + self._check(armed, mode, position, repositioning, t)

    def _due(self, armed: bool, mode: Mode, t: float) -> list[Reaction]:
        if self.pending is None:
            return []
        act, text, due = self.pending
        if not armed or mode is not Mode.HOLD:
            self.pending = None
            return []
        if t < due:
            return []
        self.pending = None
        return [Reaction(act, text, SEVERITY_CRITICAL)]

    def _react(self, act: Action, mode: Mode, text: str, t: float) -> list[Reaction]:
        """The action (or its delayed Hold) for a breach of the fence or of its margin."""
        if act is None or not (self.hold_here or not _redundant(act, mode)):
            return []
        delay = self.delay()
        if act in (Mode.RTL, Mode.LAND) and delay > 0:
            self.pending = (act, text, t + delay)
            return [Reaction(Mode.HOLD, f"Geofence: {_VERB[act]} in {delay:g} s", SEVERITY_CRITICAL)]
        return [Reaction(act, text, SEVERITY_CRITICAL)]

    def _check(self, armed: bool, mode: Mode, position: Vec3, repositioning: bool, t: float) -> list[Reaction]:
        self.hold_here = False
        why = self.outside(position) if armed else None
        if why is None:
            if self.breached and armed and self._within(position, REARM_DISTANCE):
                return []  # back inside but not yet clear of the line: the same breach
            self.breached = False
            return self._margin(armed, mode, position, repositioning, t)
        if self.breached:
            return []
        self.breached = True
        out = [Reaction(None, why, SEVERITY_CRITICAL)]
        act = from_gf_action(self.params().action)
        # PX4's navigator sets the Hold at the breach even when the Hold was flying to a reposition target
        self.hold_here = act is Mode.HOLD and mode is Mode.HOLD and repositioning
        return out + self._react(act, mode, f"Failsafe activated: geofence violated, {_VERB.get(act, '')}", t)

    def _within(self, position: Vec3, distance: float) -> bool:
        """Whether an inside ``position`` is within ``distance`` of the fence, the cylinder's height included."""
        p = self.params()
        if p.max_ver_dist > 0 and -position[2] > p.max_ver_dist - distance:
            return True
        return clearance(self.fence, p, position) < distance

    def _margin(self, armed: bool, mode: Mode, position: Vec3, repositioning: bool, t: float) -> list[Reaction]:
        p = self.params()
        why = in_margin(self.fence, p, position) if armed else None
        if why is None:
            if not (self.in_margin and armed and self._within(position, p.cont_margin + REARM_DISTANCE)):
                self.in_margin = False
            return []
        if self.in_margin:
            return []
        self.in_margin = True
        out = [Reaction(None, why, SEVERITY_WARNING)]
        act = from_gf_action(p.cont_action)
        self.hold_here = act is Mode.HOLD and mode is Mode.HOLD and repositioning
        return out + self._react(act, mode, f"Failsafe activated: geofence margin, {_VERB.get(act, '')}", t)


class Failsafes:
    def __init__(self, config: Callable[[], FailsafeConfig]) -> None:
        self.config = config
        self.fence = FenceCheck(lambda: self.config().geofence, lambda: self.config().failsafe.action_delay)
        self._gps_lost_since: float | None = None
        self._t = 0.0
        self._position_failsafe = False
        self._battery_level = 0  # 0 ok, 1 low, 2 critical, 3 emergency (warned once each)
        self._roll_since: float | None = None
        self._pitch_since: float | None = None
        self.control_lost = False
        self._rc_optional = False  # armed without manual control: its loss is no failsafe (PX4 failsafe.cpp)
        self._lost: set[Link] = set()  # the links whose silence was acted on

    @property
    def p(self) -> FailsafeParams:
        return self.config().failsafe

    @property
    def position_valid(self) -> bool:
        """PX4's horizontal local-position validity: the GPS healthy, or lost for less than the dead-reckoning time
        (EKF2_NOAID_TOUT). Without it nothing may steer by the horizontal estimate (PX4's Descend)."""
        return self._gps_lost_since is None or self._t - self._gps_lost_since < self.p.position_loss_delay

    def update(self, v: VehicleView) -> Decision:
        self._t = v.t
        reports = [
            *self._position(v),
            *self._battery(v),
            *self._attitude(v),
            *self._imu(v),
            *self.fence.update(v.armed, v.mode, v.position, v.repositioning, v.t),
            *self._manual(v),
            *self._gcs(v),
        ]
        offboard_lost = self._silent(v, Link.OFFBOARD, self.p.offboard_loss_timeout) is True
        if offboard_lost and v.mode is Mode.OFFBOARD:
            text = f"offboard setpoints lost for {self.p.offboard_loss_timeout:g} s: hold"
            reports.append(Reaction(Mode.HOLD, text, SEVERITY_WARNING))
        if not reports and not offboard_lost:
            return QUIET
        action = max((r.mode for r in reports), key=lambda a: _RANK.get(a, 1), default=None)
        return Decision(tuple(reports), action, offboard_lost, action is Mode.HOLD and self.fence.hold_here)

    def reset(self, manual_present: bool = False) -> None:
        """On arming: a new flight starts with a clean slate (the battery keeps its level)."""
        self._position_failsafe = False
        self._gps_lost_since = None
        self._roll_since = self._pitch_since = None
        self.control_lost = False
        self._rc_optional = not manual_present

    def _position(self, v: VehicleView) -> list[Reaction]:
        if v.gps_healthy:
            if self._position_failsafe:
                self._position_failsafe = False
                self._gps_lost_since = None
                return [Reaction(None, "GNSS regained", SEVERITY_INFO)]
            self._gps_lost_since = None
            return []
        if self._gps_lost_since is None:
            self._gps_lost_since = v.t
        if self._position_failsafe or self.position_valid:  # already reacted, or still dead-reckoning
            return []
        # the modes that steer by the position (and offboard, whose setpoints are positions or velocities)
        if not (v.armed and v.airborne and (spec(v.mode).requires.position or v.mode is Mode.OFFBOARD)):
            return []
        self._position_failsafe = True
        if v.mode is Mode.POSCTL:  # PX4's mode fallback: position → altitude mode, the pilot's sticks fly on
            return [Reaction(Mode.ALTCTL, "Failsafe activated: no global position, altitude mode", SEVERITY_CRITICAL)]
        return [Reaction(Mode.LAND, "Failsafe activated: no global position, descending", SEVERITY_CRITICAL)]

    def _battery(self, v: VehicleView) -> list[Reaction]:
        p, r = self.p, v.battery_remaining
        level = 3 if r < p.bat_emergency else 2 if r < p.bat_critical else 1 if r < p.bat_low else 0
        if level <= self._battery_level:
            return []
        self._battery_level = level
        text = ("Low battery", "Critical battery", "Emergency battery level")[level - 1] + f" ({r * 100:.0f} %)"
        out = [Reaction(None, text, SEVERITY_CRITICAL if level >= 2 else SEVERITY_WARNING)]
        mode = from_low_bat_act(p.low_battery_action, level) if v.armed and v.airborne else None
        if mode is not None and not _redundant(mode, v.mode):
            name = _BATTERY_LEVELS[level - 1]
            out.append(Reaction(mode, f"Failsafe activated: {name} battery, {_VERB[mode]}", SEVERITY_CRITICAL))
        return out

    def _attitude(self, v: VehicleView) -> list[Reaction]:
        p = self.p
        if not (v.armed and v.airborne) or self.control_lost:
            self._roll_since = self._pitch_since = None
            return []
        roll_bad = abs(v.roll) > math.radians(p.fd_roll)
        pitch_bad = abs(v.pitch) > math.radians(p.fd_pitch)
        self._roll_since = (self._roll_since if self._roll_since is not None else v.t) if roll_bad else None
        self._pitch_since = (self._pitch_since if self._pitch_since is not None else v.t) if pitch_bad else None
        roll_lost = self._roll_since is not None and v.t - self._roll_since >= p.fd_roll_time
        pitch_lost = self._pitch_since is not None and v.t - self._pitch_since >= p.fd_pitch_time
        if not (roll_lost or pitch_lost):
            return []
        self.control_lost = True
        text = f"Preflight Fail: Attitude failure ({'roll' if roll_lost else 'pitch'})"
        if p.flight_termination:
            return [Reaction(TERMINATE, text + ": flight termination", SEVERITY_CRITICAL)]
        return [Reaction(None, text, SEVERITY_CRITICAL)]  # PX4's default: warn only (CBRK_FLIGHTTERM = 121212)

    def _imu(self, v: VehicleView) -> list[Reaction]:
        """Gyro or accelerometer gone on this single-IMU vehicle: no angular rate or attitude to fly on, so PX4's
        fallback chain ends in termination whatever CBRK_FLIGHTTERM says."""
        if not (v.lost_imu and v.armed and v.airborne):
            return []
        return [Reaction(TERMINATE, f"Failsafe activated: {v.lost_imu} lost, flight termination", SEVERITY_CRITICAL)]

    def _manual(self, v: VehicleView) -> list[Reaction]:
        """NAV_RCL_ACT on the step the manual control signal is lost. As with PX4's COM_RCL_EXCEPT = 0 (its default)
        the loss acts in every mode, unless the vehicle was armed without manual control (then the sticks are
        optional until they come back); on the ground a manual mode falls back to HOLD (idle), so RTL never takes
        off."""
        if v.manual_present:
            self._rc_optional = False
        if not v.manual_lost or not v.armed or self._rc_optional:
            return []
        action = from_nav_dll_or_rcl_act(self.config().commander.rc_loss_action)
        if action is None:
            return []
        if not v.flying:
            return [Reaction(Mode.HOLD, "", SEVERITY_INFO)] if spec(v.mode).requires.manual_control else []
        if _redundant(action, v.mode) or v.mode is Mode.LAND:  # already there, or landing (as the battery's)
            return []
        return [Reaction(action, f"Failsafe activated: manual control lost, {_VERB[action]}", SEVERITY_CRITICAL)]

    def _silent(self, v: VehicleView, link: Link, timeout: float) -> bool | None:
        """True on the step ``link`` has been silent past ``timeout``, False on the step it is heard again after
        that, None otherwise."""
        silence = dict(v.silence).get(link) if v.silence else None
        if silence is None:
            return None
        if link not in self._lost and silence > timeout:
            self._lost.add(link)
            return True
        if link in self._lost and silence <= timeout:
            self._lost.discard(link)
            return False
        return None

    def _gcs(self, v: VehicleView) -> list[Reaction]:
        """NAV_DLL_ACT after COM_DL_LOSS_T of wall time without a ground-station heartbeat; the clock starts at the
        first one (a vehicle nobody has connected to never fails safe)."""
        p = self.p
        if p.gcs_loss_action == 0:
            return []
        lost = self._silent(v, Link.GCS, p.gcs_loss_timeout)
        if lost is False:
            return [Reaction(None, "ground station link regained", SEVERITY_INFO)]
        if lost is None:
            return []
        action = from_nav_dll_or_rcl_act(p.gcs_loss_action)
        if v.armed and v.landed is not LandedState.ON_GROUND and action is not None:
            text = f"ground station lost for {p.gcs_loss_timeout:g} s: {action.name}"
            return [Reaction(action, text, SEVERITY_CRITICAL)]
        return [Reaction(None, "ground station lost", SEVERITY_WARNING)]

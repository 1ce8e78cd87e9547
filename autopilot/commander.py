"""Vehicle state machine: arming, flight modes, landed state and auto-disarm, on simulated time.

It decides *where* to fly; the flight controller's loops decide how. Each mode yields a position setpoint
(NED position, velocity feed-forward, yaw) for the position loop, or "idle" (armed on the ground: rotors at their
minimum, no attitude control, as PX4 spins its motors at idle before take-off).

- HOLD: hold the position and yaw captured on entry. Armed on the ground it idles.
- TAKEOFF: climb to ``takeoff_altitude`` above the take-off point, then HOLD.
- MISSION: fly the waypoints (guidance); the last one is held when all are accepted.
- LAND: descend at ``land_speed`` over the position captured on entry; landed → disarm after
  ``disarm_after_land``.
- RTL: climb to ``rtl_altitude`` if lower, fly at that altitude to home or to the closest rally point if one is
  nearer (PX4 navigator/rtl.cpp with RTL_TYPE 0), then LAND there.
- ORBIT: circle a centre (DO_ORBIT; setpoints from autopilot/control/orbit.py).
- FOLLOW_TARGET: follow the FOLLOW_TARGET stream's target (autopilot/control/follow.py); without a target, hold.
- POSCTL / ALTCTL: flown with MANUAL_CONTROL sticks (autopilot/control/sticks.py), PX4's position and altitude
  modes; armed on the ground they idle until the throttle passes 65 %. Without sticks for COM_RC_LOSS_T
  (simulated time) NAV_RCL_ACT's failsafe runs.

Refusals return a reason a ground station can show (STATUSTEXT). What happened for the ground station (status
texts, mission items reached) collects in one :class:`News` value that its single consumer takes with
:meth:`Commander.take_news`; what the flight controller must act on (restart the attitude reference after a mode
switch, a mission's new speed limit) travels in the step's :class:`Setpoint`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple

from autopilot.common.geo import GRAVITY
from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.modes import LandedState, Mode
from autopilot.common.rotations import Quat, wrap_pi
from autopilot.control import follow, orbit
from autopilot.control import sticks as stick_law
from autopilot.control.envelope import EnvelopeParams, landing_speed
from autopilot.control.follow import FollowParams
from autopilot.control.guidance import (
    INTERNAL_SEQ,
    JUMP,
    LAND,
    ROI,
    ROI_NONE,
    RTL,
    TAKEOFF,
    WAYPOINT,
    Waypoint,
    WaypointGuidance,
)
from autopilot.control.orbit import OrbitParams
from autopilot.control.sticks import CENTRED, StickParams, Sticks
from autopilot.paramspec import px4

SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_INFO = 2, 4, 6  # MAV_SEVERITY
MAVLINK_MANUAL_MODES = (1, 2, 3)  # COM_RC_IN_MODE values under which MAVLink manual control counts
RC_LOSS_ACTIONS = {1: Mode.HOLD, 2: Mode.RTL, 3: Mode.LAND}  # NAV_RCL_ACT (0: warn only)
MAX_YAW_LEAD = 1.0  # rad, how far the manual yaw setpoint may run ahead of the heading


@dataclass(frozen=True)
class CommanderParams:
    takeoff_altitude: float = px4(2.5, "MIS_TAKEOFF_ALT", 0.5, 100.0, "m", "take-off altitude above the take-off point")
    rtl_altitude: float = px4(10.0, "RTL_RETURN_ALT", 1.0, 150.0, "m", "RTL return altitude above home")
    land_speed: float = px4(0.7, "MPC_LAND_SPEED", 0.1, 3.0, "m/s", "landing descent speed")
    disarm_after_land: float = px4(2.0, "COM_DISARM_LAND", 0.0, 20.0, "s", "time on the ground before auto-disarm")
    landed_altitude: float = 0.1  # m above the take-off point counted as on the ground
    landed_speed: float = 0.25  # m/s
    landed_time: float = 0.5  # s both must hold before "landed"
    reached_altitude: float = 0.2  # m: take-off and RTL climb are done within this
    reached_radius: float = 0.5  # m: RTL is over home within this
    offboard_loss_timeout: float = px4(
        1.0, "COM_OF_LOSS_T", 0.1, 60.0, "s", "wall time without offboard setpoints before HOLD"
    )
    gcs_loss_timeout: float = px4(
        10.0, "COM_DL_LOSS_T", 1.0, 300.0, "s", "wall time without a ground-station heartbeat before the failsafe"
    )
    gcs_loss_action: int = px4(2, "NAV_DLL_ACT", 0, 3, "", "ground-station loss action: 0 off, 1 hold, 2 RTL, 3 land")
    orbit: OrbitParams = field(default_factory=OrbitParams)  # MC_ORBIT_*
    follow: FollowParams = field(default_factory=FollowParams)  # FLW_TGT_*
    rc_loss_timeout: float = px4(
        0.5, "COM_RC_LOSS_T", 0.0, 35.0, "s", "simulated time without manual control input before it is lost"
    )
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
    takeoff: bool = False  # a mission's take-off item: PX4's take-off climb rate (MPC_TKO_SPEED)
    # no horizontal position (PX4's Descend): position and velocity setpoints are the state's horizontally, so the
    # loop adds no horizontal correction and the vehicle stays level instead of chasing a drifting estimate
    level: bool = False


class News(NamedTuple):
    """What happened since the last :meth:`Commander.take_news`, for the ground station."""

    events: tuple[str, ...] = ()  # status texts (MAV_SEVERITY_INFO)
    reached: tuple[int, ...] = ()  # mission items completed (MISSION_ITEM_REACHED)
    alerts: tuple[tuple[int, str], ...] = ()  # (MAV_SEVERITY, text): failures, failsafes, refusals


class MissionProgress(NamedTuple):
    started: bool  # MISSION mode was entered since the mission was loaded
    finished: bool  # every waypoint done
    next_seq: int | None  # the mission item flown to (an internal waypoint reports the item it leads to)


def rtl_destination(position: Vec3, rally_points: tuple[Vec3, ...]) -> tuple[tuple[float, float], bool]:
    """Where RTL goes: home (the origin) or the closest rally point when it is nearer, horizontally (PX4 RTL_TYPE 0,
    "closest safe point"); True when it is a rally point."""
    best, rally = (0.0, 0.0), False
    d_best = math.hypot(position[0], position[1])
    for r in rally_points:
        d = math.hypot(position[0] - r[0], position[1] - r[1])
        if d < d_best:
            best, rally, d_best = (r[0], r[1]), True, d
    return best, rally


class Commander:
    def __init__(self, params: CommanderParams, guidance: WaypointGuidance) -> None:
        self.p = params
        self.guidance = guidance
        self.armed = False
        self.mode = Mode.HOLD
        self.landed = LandedState.ON_GROUND
        self.mission_started = False  # MISSION mode was entered since the mission was loaded
        self.offboard: OffboardTarget | None = None  # set while a fresh setpoint stream exists
        self._events: list[str] = []  # News.events, until taken
        self._reached: list[int] = []  # News.reached, until taken
        self._alerts: list[tuple[int, str]] = []  # News.alerts, until taken
        self._speed_request: float | None = None  # a mission's DO_CHANGE_SPEED, for the next Setpoint
        self._mode_changed = False  # set on every switch, reported by the next Setpoint
        self._anchor: Vec3 = ZERO3  # position captured on entering HOLD / LAND / TAKEOFF
        self._yaw = 0.0
        self._ground_z = 0.0  # NED z of the take-off point
        self._rtl_phase = 0
        self._rtl_z = 0.0  # NED z RTL flies home at, fixed when RTL starts
        self._rtl_xy = (0.0, 0.0)  # where RTL goes (home or a rally point), fixed when RTL starts
        self._rtl_rally = False
        self.rally_points: tuple[Vec3, ...] = ()  # NED, from a rally upload
        self._mission_landing: int | None = None  # seq of the mission's LAND item while it is being flown
        self._offboard_src: OffboardTarget | None = None  # the target as it arrived, and as resolved (_resolve)
        self._offboard_local: OffboardTarget | None = None
        self._offboard_t: float | None = None  # controller time of the last OFFBOARD setpoint (yaw-rate clock)
        self._roi: Vec3 | None = None  # a mission's DO_SET_ROI_LOCATION: NaN-yaw items face it
        self._noted: set[int] = set()  # mission items whose "acts on nothing" text was said
        self._touched_down = False  # landed after flying, not disarmed yet: PX4 disarms after COM_DISARM_LAND
        self._landed_since: float | None = None
        self._airborne = False
        self.takeoff_altitude = params.takeoff_altitude  # m; MIS_TAKEOFF_ALT or a takeoff command changes it
        self.orbit: orbit.Orbit | None = None  # the orbit flown in ORBIT mode
        self.target: follow.TargetEstimate | None = None  # the FOLLOW_TARGET estimate; None: no (or a lost) target
        self._follow: follow.FollowState | None = None  # while following a target in FOLLOW_TARGET
        self._follow_z = 0.0  # NED z when FOLLOW_TARGET started (its 2D altitude keeps at least this height)
        self._follow_t = 0.0
        self.manual_sticks: Sticks | None = None  # the newest MANUAL_CONTROL input (already checked)
        self._manual_t: float | None = None  # simulated time it arrived
        self._manual_lost = False  # no input for COM_RC_LOSS_T since the last one
        self._manual_clock: float | None = None  # time of the last manual-mode step (yaw-rate clock)
        self._xy_lock: tuple[float, float] | None = None  # position mode's held position (None: flying the sticks)
        self._z_lock: float | None = None  # the manual modes' held altitude (None: climbing or descending)
        self._yawing = False  # the yaw stick is turning the heading
        self._accel_xy = stick_law.acceleration_start((0.0, 0.0))  # MPC_POS_MODE 4's state
        self._manual_lost_at_arming = False  # armed without sticks: their loss is no failsafe (PX4 failsafe.cpp)
        self.envelope: EnvelopeParams | None = None  # PX4's envelope (the flight controller's configuration)
        self.position_valid = True  # the horizontal position estimate may be steered by (Failsafes.position_valid)
        self._descending_blind = False  # a landing flown without a position (PX4's Descend)
        self._t = 0.0  # controller time of the last setpoint
        self._position: Vec3 = ZERO3  # vehicle position at the last setpoint
        self._leg: tuple[int, Vec3] | None = None  # (guidance index, start) of the mission leg flown
        self._hold_leg: Vec3 | None = None  # start of a DO_REPOSITION's leg
        self._rtl_leg: Vec3 = ZERO3  # where RTL's return leg started
        self._rtl_wait: float | None = None  # when RTL reached RTL_DESCEND_ALT over home
        self._armed_at: float | None = None  # controller time of arming (COM_DISARM_PRFLT)

    @property
    def ground_z(self) -> float:
        """NED z of the take-off point (where the vehicle was armed)."""
        return self._ground_z

    def mission_progress(self) -> MissionProgress:
        g = self.guidance
        nxt = next((w.seq for w in g.waypoints[g.active :] if w.seq >= 0 and w.kind != JUMP), None)
        return MissionProgress(self.mission_started, g.finished, nxt)

    def report(self, text: str, severity: int = SEVERITY_WARNING) -> None:
        """Tell the ground station something that went wrong (a failure, a failsafe), with its MAV_SEVERITY."""
        self._alerts.append((severity, text))

    def take_news(self) -> News:
        """Everything that happened since the last call (events, reached items, alerts), handed over once."""
        if not self._events and not self._reached and not self._alerts:
            return _NO_NEWS
        news = News(tuple(self._events), tuple(self._reached), tuple(self._alerts))
        self._events.clear()
        self._reached.clear()
        self._alerts.clear()
        return news

    def load_mission(self, waypoints: tuple[Waypoint, ...], index: int, new: bool, position: Vec3 | None,
                     yaw: float) -> None:  # fmt: skip
        """Replace the mission (``new``: an upload or a clear) or move its current item to ``index``; MISSION mode
        flies on from ``position`` (None: no state yet), or holds there when the mission is now empty."""
        self.guidance.restart(waypoints, index, keep_jumps=not new)
        self._mission_landing = None  # a landing in progress belongs to the old mission or the old current item
        if new:
            self._reached.clear()
            self._speed_request = None
            self._roi = None
            self._noted.clear()
            self.mission_started = self.mode is Mode.MISSION  # an upload in MISSION mode is flown at once
        if self.mode is Mode.MISSION and position is not None:
            if waypoints:
                self._capture(position, yaw)
            else:
                self.set_mode(Mode.HOLD, position, yaw)

    # --- requests (from the ground station, or headless start) -------------------------------------------------

    def arm(self, position: Vec3, yaw: float, force: bool = False) -> tuple[bool, str]:
        if self.armed:
            return True, "already armed"
        if not force and self.landed != LandedState.ON_GROUND:
            return False, "arming refused: not on the ground"
        self.armed = True
        self._armed_at = self._t
        self._touched_down = False
        self._ground_z = position[2]
        self._capture(position, yaw)
        self._landed_since = None
        self._airborne = False
        self._manual_lost_at_arming = not self.manual_present
        self._events.append("armed")
        return True, "armed"

    def disarm(self, force: bool = False) -> tuple[bool, str]:
        if not self.armed:
            return True, "already disarmed"
        if not force and self.landed not in (LandedState.ON_GROUND,):
            return False, "disarming refused: in the air (use force to kill the motors)"
        self.armed = False
        self.mode = Mode.HOLD
        self._events.append("disarmed")
        return True, "disarmed"

    def set_mode(self, mode: Mode, position: Vec3, yaw: float) -> tuple[bool, str]:
        if mode is Mode.MISSION and not self.guidance.waypoints:
            return False, "mission mode refused: no mission"
        if mode is Mode.OFFBOARD and self.offboard is None:
            return False, "offboard refused: no setpoint stream"
        if mode in (Mode.ORBIT, Mode.FOLLOW_TARGET) and not (self.armed and self._airborne):
            return False, f"{mode.name.lower().replace('_', ' ')} refused: not flying"
        if mode.manual and not self.manual_present:
            return False, f"{mode.name} refused: No manual control input"  # PX4's check_modes_manual_control
        if mode.needs_position and not self.position_valid:  # PX4 denies a mode whose requirements are not met
            return False, f"{mode.name} refused: no global position"
        if mode is self.mode:
            return True, f"already in {mode.name}"
        if mode is Mode.MISSION:
            if self.guidance.finished and self.landed is LandedState.ON_GROUND:
                self.guidance.restart(self.guidance.waypoints, 0)  # flown and landed: fly it again, as PX4 does
                self._reached.clear()
                self._roi = None
            self.mission_started = True
        self.mode = mode
        self._mode_changed = True
        self._capture(position, yaw)
        self._rtl_phase = 0
        self._mission_landing = None
        self._offboard_t = None
        if mode is Mode.ORBIT:  # PX4 FlightTaskOrbit::activate: 1 m around the vehicle's position at 1 m/s
            r, v = orbit.sanitize(orbit.RADIUS_MIN, orbit.DEFAULT_VELOCITY, self.p.orbit.radius_max)
            self.orbit = orbit.Orbit(position, r, v, self.p.orbit.yaw_mode, yaw)
        self._follow = None
        self._follow_z = position[2]
        if mode.manual:  # PX4 FlightTaskManualAltitude/Position::activate: hold where the switch happened
            self._xy_lock, self._z_lock = (position[0], position[1]), position[2]
            self._manual_clock = None
            self._yawing = False
        self._leg = None
        self._hold_leg = None
        return True, f"mode {mode.name}"

    def start_orbit(self, center: tuple[float, float] | None, z: float, radius: float, velocity: float,
                    yaw_behaviour: float, position: Vec3, yaw: float) -> tuple[bool, str]:  # fmt: skip
        """DO_ORBIT: switch to ORBIT (or change the orbit flown) as PX4's FlightTaskOrbit::applyCommandParameters
        does: NaN radius, velocity, yaw behaviour, centre (north, east) or altitude (NED z) keep the current value
        (on a new orbit: 1 m at 1 m/s around the vehicle, MC_ORBIT_YAW_MOD); a radius's sign is the direction
        (> 0 clockwise). Returns (ok, text): the text says what was clipped, if anything."""
        if self.mode is not Mode.ORBIT or self.orbit is None:
            ok, why = self.set_mode(Mode.ORBIT, position, yaw)
            if not ok:
                return ok, why
        assert self.orbit is not None
        o = self.orbit
        clockwise = o.velocity > 0
        r, v = o.radius, abs(o.velocity)
        if math.isfinite(radius):
            clockwise = radius > 0
            r = abs(radius)
        if math.isfinite(velocity):
            v = velocity
        r2, v2 = orbit.sanitize(r, v if clockwise else -v, self.p.orbit.radius_max)
        c = o.center
        if center is not None:
            c = (center[0], center[1], c[2])
        if math.isfinite(z):
            c = (c[0], c[1], z)
        behaviour = int(yaw_behaviour) if math.isfinite(yaw_behaviour) else o.yaw_behaviour
        self.orbit = orbit.Orbit(c, r2, v2, behaviour, yaw)
        notes = []
        if r2 != r:
            notes.append(f"radius {r2:g} m")
        if abs(v2) != abs(v):
            notes.append(f"speed {abs(v2):.2f} m/s")
        return True, ("orbit: " + ", ".join(notes) + " (limits)") if notes else "orbit"

    def set_target(self, position: Vec3 | None, velocity: Vec3 | None, t: float) -> None:
        """A FOLLOW_TARGET measurement (NED) at controller time ``t``; None: the stream is lost."""
        if position is None:
            self.target = None
            return
        self.target = follow.fuse(self.target, position, velocity, t, self.p.follow.responsiveness)

    def reposition(self, target: Vec3, yaw: float) -> tuple[bool, str]:
        """Fly to ``target`` and hold there (DO_REPOSITION); armed and airborne only."""
        if not self.armed or not self._airborne:
            return False, "reposition refused: not flying"
        if self.mode is not Mode.HOLD:
            self.mode = Mode.HOLD
            self._mode_changed = True
        self._anchor = target
        self._hold_leg = self._position
        if not math.isnan(yaw):
            self._yaw = yaw
        return True, "repositioning"

    def manual_input(self, sticks: Sticks, t: float) -> bool:
        """The newest valid stick input (MANUAL_CONTROL) at simulated time ``t``; False when COM_RC_IN_MODE takes no
        MAVLink manual control (0 RC only, 4 none), as PX4's manual control selector."""
        if self.p.rc_in_mode not in MAVLINK_MANUAL_MODES or not sticks.finite:  # never fly NaN
            return False
        self.manual_sticks = sticks
        self._manual_lost_at_arming = False  # PX4 failsafe.cpp clears it whenever the signal is present
        if self._manual_lost and self._manual_t is not None:
            self._manual_lost = False
            self._events.append(f"Manual control regained after {t - self._manual_t:.1f}s")  # PX4 commander's text
        self._manual_t = t
        return True

    @property
    def manual_present(self) -> bool:
        """Manual control input exists and has not timed out (PX4's manual_control_signal_lost is clear)."""
        return self.manual_sticks is not None and not self._manual_lost

    def _capture(self, position: Vec3, yaw: float) -> None:
        self._anchor = position
        self._yaw = yaw

    # --- one step ------------------------------------------------------------------------------------------------

    def setpoint(self, t: float, position: Vec3, velocity: Vec3, yaw: float) -> Setpoint:
        """The position-loop setpoint for this step; also advances take-off/RTL phases and landing detection."""
        sp = self._setpoint(t, position, velocity, yaw)
        if self._mode_changed or self._speed_request is not None:
            sp = replace(sp, mode_changed=self._mode_changed, speed_limit=self._speed_request)
            self._mode_changed = False
            self._speed_request = None
        return sp

    def _setpoint(self, t: float, position: Vec3, velocity: Vec3, yaw: float) -> Setpoint:
        p = self.p
        self._t, self._position = t, position
        height = self._ground_z - position[2]
        self._update_landed(t, height, velocity)
        self._watch_manual(t, position, yaw)
        self._preflight_disarm(t)
        if not self.armed:
            return Setpoint(position, ZERO3, yaw, idle=True)
        mode = self.mode
        if mode.manual:
            return self._manual(t, position, velocity, yaw)
        if mode is Mode.HOLD:
            if not self._airborne:
                return Setpoint(position, ZERO3, yaw, idle=True)
            return Setpoint(self._anchor, ZERO3, self._yaw, leg_start=self._hold_leg)
        if mode is Mode.TAKEOFF:
            target_z = self._ground_z - self.takeoff_altitude
            if abs(position[2] - target_z) < p.reached_altitude:
                self.set_mode(Mode.HOLD, (self._anchor[0], self._anchor[1], target_z), self._yaw)
                self._events.append("takeoff complete")
            return Setpoint((self._anchor[0], self._anchor[1], target_z), ZERO3, self._yaw)
        if mode is Mode.MISSION:
            g = self.guidance
            # a LAND item is done on touchdown (_update_landed), not on reaching the point above it
            landing_item = not g.finished and g.waypoints[g.active].kind == LAND
            done = None if landing_item else g.update(position, yaw, t)
            if done is not None:
                seq = g.waypoints[done].seq
                if seq != INTERNAL_SEQ:
                    self._reached.append(seq if seq >= 0 else done)
                if not math.isnan(g.waypoints[done].speed):
                    self._speed_request = g.waypoints[done].speed
                self._act(g.waypoints[done])
                if g.finished:
                    self._events.append("mission finished, holding")
            wp = g.target
            if wp is not None and wp.kind == LAND and not g.finished and self._mission_landing is None:
                if not self._airborne:  # already on the ground: nothing to fly
                    g.active = len(g.waypoints)
                    self._reached.append(wp.seq)
                    return Setpoint(self._anchor, ZERO3, self._yaw)
                # like PX4: the LAND item is flown in MISSION mode and counts as reached on touchdown
                self._mission_landing = wp.seq
                self._anchor = position if math.isnan(wp.position[0]) else wp.position
            if self._mission_landing is not None:  # descending, or landed and waiting for the disarm
                return self._land_setpoint(position, velocity)
            if wp is None:
                return Setpoint(self._anchor, ZERO3, self._yaw)
            if wp.kind == RTL and not g.finished:
                # the mission ends in RTL mode; the item counts as reached when it is entered
                g.active = len(g.waypoints)
                self._reached.append(wp.seq)
                self.set_mode(Mode.RTL, position, yaw)
                return self._setpoint(t, position, velocity, yaw)
            return Setpoint(wp.position, ZERO3, self._mission_yaw(wp, position), leg_start=self._leg_start(position),
                            takeoff=wp.action == TAKEOFF)  # fmt: skip
        if mode is Mode.LAND:
            return self._land_setpoint(position, velocity)
        if mode is Mode.RTL:
            return self._rtl(position)
        if mode is Mode.ORBIT and self.orbit is not None:
            osp = orbit.setpoint(self.orbit, position, yaw)
            return Setpoint(osp.position, osp.velocity, osp.yaw, acceleration=osp.acceleration)
        if mode is Mode.FOLLOW_TARGET:
            return self._follow_setpoint(t, position, yaw)
        if mode is Mode.OFFBOARD:
            o = self.offboard
            if o is None:  # the stream stopped between two checks: hold
                return Setpoint(self._anchor, ZERO3, self._yaw)
            if o.position is not None or (o.attitude is None and o.thrust is None and o.rates == ZERO3):
                o = self._resolve(o, position, yaw)
                dt = 0.0 if self._offboard_t is None else min(max(t - self._offboard_t, 0.0), 0.1)
                self._offboard_t = t
                if o.yaw is not None:
                    self._yaw = o.yaw
                elif o.yaw_rate is not None:  # integrated on the controller's clock, as PX4 integrates yawspeed
                    self._yaw = wrap_pi(self._yaw + o.yaw_rate * dt)
                target = o.position if o.position is not None else position
                return Setpoint(target, o.velocity, self._yaw)
            return Setpoint(position, ZERO3, yaw, offboard=o)
        return Setpoint(self._anchor, ZERO3, self._yaw)  # pragma: no cover - every mode is handled above

    def _follow_setpoint(self, t: float, position: Vec3, yaw: float) -> Setpoint:
        """Follow the target; with none (never seen, or lost) hold where the vehicle was, as PX4 does."""
        est, fp = self.target, self.p.follow
        if est is None:
            if self._follow is not None:  # just lost: hold here
                self._follow = None
                self._capture(position, yaw)
            return Setpoint(self._anchor, ZERO3, self._yaw)
        if self._follow is None:
            self._follow = follow.start(est, t, position, fp)
            self._follow_t = t
        dt = min(max(t - self._follow_t, 0.0), 0.1)
        self._follow_t = t
        f = follow.setpoint(fp, est, t, dt, position, self._yaw, self._follow_z, 0.0, self._follow)
        self._follow = f.state
        self._yaw = f.yaw
        return Setpoint(f.position, f.velocity, f.yaw)

    def _land_setpoint(self, position: Vec3, velocity: Vec3) -> Setpoint:
        """Descend over the landing point: at MPC_LAND_SPEED, or with PX4's envelope by its height profile. With
        no horizontal position, level wherever the vehicle is (PX4's Descend, FlightTaskDescend: no horizontal
        setpoint, the land speed)."""
        speed = self.p.land_speed
        if self.envelope is not None:
            speed = landing_speed(self._ground_z - position[2], self.envelope, speed)
        if not self.position_valid:
            self._descending_blind = True
            return Setpoint(position, (velocity[0], velocity[1], speed), self._yaw, level=True)
        if self._descending_blind:
            # the position is back: PX4 leaves Descend for Land, which lands where the vehicle is, not where a
            # landing began before the position was lost (a mission's landing item keeps its own point)
            self._descending_blind = False
            if self.mode is Mode.LAND:
                self._anchor = position
        return Setpoint((self._anchor[0], self._anchor[1], position[2]), (0.0, 0.0, speed), self._yaw)

    def _leg_start(self, position: Vec3) -> Vec3:
        """Where the mission leg to the active waypoint starts: the previous waypoint when the vehicle left it
        (within 10 m: it was just accepted there), else where the vehicle was when the leg began (the first leg, a
        new current item, a jump, an item without a position), so a leg never pulls the vehicle back to a line it
        never flew."""
        g = self.guidance
        if self._leg is None or self._leg[0] != g.active:
            prev = g.waypoints[g.active - 1] if 0 < g.active <= len(g.waypoints) else None
            near = prev is not None and prev.kind == WAYPOINT and math.dist(prev.position, position) < 10.0
            self._leg = (g.active, prev.position if near and prev is not None else position)
        return self._leg[1]

    def _preflight_disarm(self, t: float) -> None:
        """PX4's COM_DISARM_PRFLT: armed on the ground and no take-off within that time → disarm."""
        e = self.envelope
        if e is None or e.disarm_preflight <= 0 or not self.armed or self._armed_at is None:
            return
        if self._airborne or self._touched_down or self.mode is Mode.TAKEOFF:
            self._armed_at = None  # it took off (or is taking off): landing has its own disarm
            return
        if t - self._armed_at >= e.disarm_preflight:
            self.armed = False
            self.mode = Mode.HOLD
            self._armed_at = None
            self._events.append("disarmed: no take-off (COM_DISARM_PRFLT)")

    def _act(self, wp: Waypoint) -> None:
        """What a passed mission item does besides moving on: the region of interest, its status text (once)."""
        if wp.action == ROI:
            self._roi = wp.roi
        elif wp.action == ROI_NONE:
            self._roi = None
        if wp.note and wp.seq not in self._noted:
            self._noted.add(wp.seq)
            self._events.append(wp.note)

    def _mission_yaw(self, wp: Waypoint, position: Vec3) -> float:
        """The item's yaw; NaN: PX4's MPC_YAW_MODE 0 (its default), face the waypoint flown to, or the region of
        interest while one is set; within max(acceptance radius, 1 m) horizontally the heading is kept."""
        if not math.isnan(wp.yaw):
            return wp.yaw
        mode = self.envelope.yaw_mode if self.envelope is not None else 0
        point = self._roi if self._roi is not None else (wp.position if wp.kind == WAYPOINT else None)
        if point is not None and self._roi is None and mode in (1, 2):  # towards / away from home
            point = (0.0, 0.0, 0.0)
        if point is not None:
            dn, de = point[0] - position[0], point[1] - position[1]
            if mode == 2:
                dn, de = -dn, -de
            if mode == 3 and self._roi is None and self._leg is not None:  # along the leg flown
                dn, de = point[0] - self._leg[1][0], point[1] - self._leg[1][1]
            if math.hypot(dn, de) > max(min(wp.acceptance_radius, 1e3), 1.0):
                self._yaw = math.atan2(de, dn)
        return self._yaw

    def _resolve(self, o: OffboardTarget, position: Vec3, yaw: float) -> OffboardTarget:
        """A body-frame or offset target in local NED, resolved once, at the vehicle's yaw and position when the
        commander first sees it (PX4 rotates a BODY_NED setpoint on arrival)."""
        if not (o.body or o.offset):
            return o
        if o is not self._offboard_src:
            c, s = math.cos(yaw), math.sin(yaw)

            def turn(v: Vec3) -> Vec3:
                return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]) if o.body else v

            pos = o.position
            if pos is not None:
                d = turn(pos)
                pos = (position[0] + d[0], position[1] + d[1], position[2] + d[2]) if o.offset else d
            self._offboard_src = o
            self._offboard_local = replace(o, position=pos, velocity=turn(o.velocity), body=False, offset=False)
        assert self._offboard_local is not None
        return self._offboard_local

    def _watch_manual(self, t: float, position: Vec3, yaw: float) -> None:
        """PX4's manual-control loss: COM_RC_LOSS_T without input → "Manual control lost" and NAV_RCL_ACT's mode.
        As with PX4's COM_RCL_EXCEPT = 0 (its default) the loss acts in every mode, unless the vehicle was armed
        without manual control (PX4 failsafe.cpp: then the sticks are optional until they come back); on the
        ground a manual mode falls back to HOLD (idle) instead, so RTL never takes off."""
        p = self.p
        if self._manual_t is None or self._manual_lost or t - self._manual_t <= p.rc_loss_timeout:
            return
        self._manual_lost = True
        self._alerts.append((SEVERITY_CRITICAL, "Manual control lost"))
        action = RC_LOSS_ACTIONS.get(p.rc_loss_action)
        if not self.armed or action is None or self._manual_lost_at_arming:
            return
        if not self._airborne:
            if self.mode.manual:
                self.set_mode(Mode.HOLD, position, yaw)
            return
        if self.mode is action or self.mode is Mode.LAND:  # already there, or landing (as the battery failsafe)
            return
        self.set_mode(action, position, yaw)
        verb = {Mode.HOLD: "holding", Mode.RTL: "returning", Mode.LAND: "landing"}[action]
        self._alerts.append((SEVERITY_CRITICAL, f"Failsafe activated: manual control lost, {verb}"))

    def _manual(self, t: float, position: Vec3, velocity: Vec3, yaw: float) -> Setpoint:
        """POSCTL and ALTCTL (PX4 FlightTaskManualAcceleration, FlightTaskManualPosition and
        FlightTaskManualAltitude with the stick law of autopilot/control/sticks.py): velocity from the sticks,
        position locked once the sticks are centred and the velocity setpoint has braked to zero (MPC_POS_MODE 4)
        or the speed is below MPC_HOLD_MAX_XY (mode 0), altitude locked below MPC_HOLD_MAX_Z; in ALTCTL the
        pitch/roll sticks set the tilt and nothing holds the horizontal position."""
        law = self.p.sticks
        s = self.manual_sticks if self.manual_present and self.manual_sticks is not None else CENTRED
        if self._manual_clock is None:  # just switched: the velocity setpoint starts at the vehicle's
            self._accel_xy = stick_law.acceleration_start((velocity[0], velocity[1]))
        dt = 0.0 if self._manual_clock is None else min(max(t - self._manual_clock, 0.0), 0.1)
        self._manual_clock = t
        if not self._airborne and not stick_law.wants_takeoff(s):
            # armed on the ground: idle until the throttle asks for a take-off (PX4 _checkTakeoff)
            self._xy_lock, self._z_lock, self._yaw = (position[0], position[1]), position[2], yaw
            self._accel_xy = stick_law.acceleration_start((0.0, 0.0))
            return Setpoint(position, ZERO3, yaw, idle=True)
        rate = stick_law.yaw_rate(s, law)
        if rate != 0.0:
            # the setpoint leads the heading by at most MAX_YAW_LEAD, so a turn faster than the attitude loop
            # follows never winds the error past half a turn (which would reverse it)
            lead = wrap_pi(self._yaw + rate * dt - yaw)
            self._yaw = wrap_pi(yaw + max(-MAX_YAW_LEAD, min(MAX_YAW_LEAD, lead)))
            self._yawing = True
        elif self._yawing:  # PX4 StickYaw::updateYawLock: hold the heading where the turn stopped
            self._yaw, self._yawing = yaw, False
        accel = ZERO3
        if self.mode is Mode.ALTCTL:
            an, ae = stick_law.tilt_acceleration(s, law, self._yaw, GRAVITY)
            accel = (an, ae, 0.0)
            # position and velocity setpoints equal to the state: the loop adds no horizontal correction
            xy, vxy = (position[0], position[1]), (velocity[0], velocity[1])
        elif law.pos_mode == stick_law.POS_MODE_ACCELERATION:
            # PX4's default (FlightTaskManualAcceleration): the position locks as soon as the braked velocity
            # setpoint is zero, and opens again when the sticks move it (StickAccelerationXY::lockPosition)
            self._accel_xy, (an, ae) = stick_law.acceleration_step(self._accel_xy, s, law, self._yaw, dt, GRAVITY)
            vxy = self._accel_xy.velocity
            moving = vxy[0] ** 2 + vxy[1] ** 2 > 1e-7
            if not moving and self._xy_lock is None:
                self._xy_lock = (position[0], position[1])
            elif moving:
                self._xy_lock = None
            accel = (an, ae, 0.0)
            xy = self._xy_lock if self._xy_lock is not None else (position[0], position[1])
        else:  # MPC_POS_MODE 0, FlightTaskManualPosition
            vn, ve = stick_law.horizontal_velocity(s, law, self._yaw)
            if vn != 0.0 or ve != 0.0:
                self._xy_lock = None
            elif self._xy_lock is None and math.hypot(velocity[0], velocity[1]) < law.hold_max_xy:
                self._xy_lock = (position[0], position[1])
            xy = self._xy_lock if self._xy_lock is not None else (position[0], position[1])
            vxy = (vn, ve)  # centred and still fast: velocity 0 at the current position, i.e. brake
        vz = stick_law.climb_velocity(s, law)
        if vz != 0.0:
            self._z_lock = None
        elif self._z_lock is None and abs(velocity[2]) < law.hold_max_z:
            self._z_lock = position[2]
        z = self._z_lock if self._z_lock is not None else position[2]
        return Setpoint((xy[0], xy[1], z), (vxy[0], vxy[1], vz), self._yaw, acceleration=accel)

    def _rtl(self, position: Vec3) -> Setpoint:
        p = self.p
        z_rtl = min(self._ground_z - p.rtl_altitude, position[2]) if self._rtl_phase == 0 else self._rtl_z
        if self._rtl_phase == 0:
            self._rtl_z = z_rtl
            self._rtl_phase = 1
            self._rtl_xy, self._rtl_rally = rtl_destination(position, self.rally_points)
        x, y = self._rtl_xy
        if self._rtl_phase == 1:
            if abs(position[2] - self._rtl_z) < p.reached_altitude:
                self._rtl_phase = 2
            return Setpoint((self._anchor[0], self._anchor[1], self._rtl_z), ZERO3, self._yaw)
        if self._rtl_phase == 2:
            self._rtl_leg, self._rtl_phase, self._rtl_wait = position, 3, None
        e = self.envelope
        if e is not None and self._rtl_phase == 4:  # over the destination: down to RTL_DESCEND_ALT, wait RTL_LAND_DELAY
            z = self._ground_z - e.rtl_descend_alt
            if self._rtl_wait is None and abs(position[2] - z) < p.reached_altitude:
                self._rtl_wait = self._t
            if self._rtl_wait is not None and 0 <= e.rtl_land_delay <= self._t - self._rtl_wait:
                self._land_at_destination(position)
            return Setpoint((x, y, z), ZERO3, self._yaw)
        if math.hypot(position[0] - x, position[1] - y) < p.reached_radius:
            if e is not None and self._ground_z - position[2] > e.rtl_descend_alt + p.reached_altitude:
                self._rtl_phase = 4
                return self._rtl(position)
            self._land_at_destination(position)
        return Setpoint((x, y, self._rtl_z), ZERO3, self._yaw, leg_start=self._rtl_leg)

    def _land_at_destination(self, position: Vec3) -> None:
        x, y = self._rtl_xy
        self.mode = Mode.LAND
        self._mode_changed = True
        self._capture((x, y, position[2]), self._yaw)
        self._events.append("rally point reached, landing" if self._rtl_rally else "home reached, landing")

    @property
    def _landing(self) -> bool:
        return self.mode is Mode.LAND or (self.mode is Mode.MISSION and self._mission_landing is not None)

    def _update_landed(self, t: float, height: float, velocity: Vec3) -> None:
        p = self.p
        # PX4's land detector ignores the horizontal velocity while it is not valid (a dead-reckoned one drifts)
        vxy2 = velocity[0] ** 2 + velocity[1] ** 2 if self.position_valid else 0.0
        speed = math.sqrt(vxy2 + velocity[2] ** 2)
        if height > p.landed_altitude:
            self._airborne = True
        near_ground = height < p.landed_altitude and speed < p.landed_speed
        if not near_ground:
            self._landed_since = None
            if self.armed and self._airborne:
                self.landed = (
                    LandedState.LANDING
                    if self._landing
                    else (LandedState.TAKEOFF if self.mode is Mode.TAKEOFF else LandedState.IN_AIR)
                )
            return
        if self._landed_since is None:
            self._landed_since = t
        if t - self._landed_since >= p.landed_time:
            if self._airborne and self.armed:
                self._events.append("landed")
                self._touched_down = True
                if self._mission_landing is not None and self.mode is Mode.MISSION:
                    self._reached.append(self._mission_landing)
                    self.guidance.active = len(self.guidance.waypoints)
                    self._events.append("mission finished: landed")
            self._airborne = False
            self.landed = LandedState.ON_GROUND
            if self.armed and self._touched_down and t - self._landed_since >= p.landed_time + p.disarm_after_land:
                # whatever the mode (a GCS may switch to HOLD on the ground): PX4's COM_DISARM_LAND
                self.armed = False
                self._touched_down = False
                self.mode = Mode.HOLD
                self._mission_landing = None
                self._events.append("disarmed after landing")


_NO_NEWS = News()

"""Vehicle state machine: arming, flight modes, landed state and auto-disarm, on simulated time.

It decides *where* to fly; the flight controller's loops decide how. Each mode yields a position setpoint
(NED position, velocity feed-forward, yaw) for the position loop, or "idle" (armed on the ground: rotors at their
minimum, no attitude control, as PX4 spins its motors at idle before take-off).

- HOLD: hold the position and yaw captured on entry. Armed on the ground it idles.
- TAKEOFF: climb to ``takeoff_altitude`` above the take-off point, then HOLD.
- MISSION: fly the waypoints (guidance); the last one is held when all are accepted.
- LAND: descend at ``land_speed`` over the position captured on entry; landed → disarm after
  ``disarm_after_land``.
- RTL: climb to ``rtl_altitude`` if lower, fly home at that altitude, then LAND.

Refusals return a reason a ground station can show (STATUSTEXT). What happened for the ground station (status
texts, mission items reached) collects in one :class:`News` value that its single consumer takes with
:meth:`Commander.take_news`; what the flight controller must act on (restart the attitude reference after a mode
switch, a mission's new speed limit) travels in the step's :class:`Setpoint`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

from autopilot.common.linalg3 import ZERO3, Vec3
from autopilot.common.modes import LandedState, Mode
from autopilot.common.rotations import Quat, wrap_pi
from autopilot.control.envelope import EnvelopeParams, landing_speed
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

SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_INFO = 2, 4, 6  # MAV_SEVERITY


@dataclass(frozen=True)
class CommanderParams:
    takeoff_altitude: float = 2.5  # m above the take-off point (PX4 MIS_TAKEOFF_ALT)
    rtl_altitude: float = 10.0  # m above home (PX4 RTL_RETURN_ALT)
    land_speed: float = 0.7  # m/s (PX4 MPC_LAND_SPEED)
    disarm_after_land: float = 2.0  # s on the ground before auto-disarm (PX4 COM_DISARM_LAND)
    landed_altitude: float = 0.1  # m above the take-off point counted as on the ground
    landed_speed: float = 0.25  # m/s
    landed_time: float = 0.5  # s both must hold before "landed"
    reached_altitude: float = 0.2  # m: take-off and RTL climb are done within this
    reached_radius: float = 0.5  # m: RTL is over home within this
    offboard_loss_timeout: float = 1.0  # s wall without offboard setpoints before falling back to HOLD
    gcs_loss_timeout: float = 10.0  # s wall without a ground-station heartbeat (PX4 COM_DL_LOSS_T)
    gcs_loss_action: int = 2  # 0 off, 1 hold, 2 RTL, 3 land (PX4 NAV_DLL_ACT numbering)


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
    leg_start: Vec3 | None = None  # start of the straight leg to ``position`` (PX4's envelope keeps to the line)
    takeoff: bool = False  # a mission's take-off item: PX4's take-off climb rate (MPC_TKO_SPEED)


class News(NamedTuple):
    """What happened since the last :meth:`Commander.take_news`, for the ground station."""

    events: tuple[str, ...] = ()  # status texts (MAV_SEVERITY_INFO)
    reached: tuple[int, ...] = ()  # mission items completed (MISSION_ITEM_REACHED)
    alerts: tuple[tuple[int, str], ...] = ()  # (MAV_SEVERITY, text): failures, failsafes, refusals


class MissionProgress(NamedTuple):
    started: bool  # MISSION mode was entered since the mission was loaded
    finished: bool  # every waypoint done
    next_seq: int | None  # the mission item flown to (an internal waypoint reports the item it leads to)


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
        self.envelope: EnvelopeParams | None = None  # PX4's envelope (the flight controller's configuration)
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
        self._leg = None
        self._hold_leg = None
        return True, f"mode {mode.name}"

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
        self._preflight_disarm(t)
        if not self.armed:
            return Setpoint(position, ZERO3, yaw, idle=True)
        mode = self.mode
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
                return self._land_setpoint(position)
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
            return self._land_setpoint(position)
        if mode is Mode.RTL:
            return self._rtl(position)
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

    def _land_setpoint(self, position: Vec3) -> Setpoint:
        """Descend over the landing point: at MPC_LAND_SPEED, or with PX4's envelope by its height profile."""
        speed = self.p.land_speed
        if self.envelope is not None:
            speed = landing_speed(self._ground_z - position[2], self.envelope, speed)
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

    def _rtl(self, position: Vec3) -> Setpoint:
        p = self.p
        z_rtl = min(self._ground_z - p.rtl_altitude, position[2]) if self._rtl_phase == 0 else self._rtl_z
        if self._rtl_phase == 0:
            self._rtl_z = z_rtl
            self._rtl_phase = 1
        if self._rtl_phase == 1:
            if abs(position[2] - self._rtl_z) < p.reached_altitude:
                self._rtl_phase = 2
            return Setpoint((self._anchor[0], self._anchor[1], self._rtl_z), ZERO3, self._yaw)
        if self._rtl_phase == 2:
            self._rtl_leg, self._rtl_phase, self._rtl_wait = position, 3, None
        e = self.envelope
        if e is not None and self._rtl_phase == 4:  # over home: down to RTL_DESCEND_ALT, wait RTL_LAND_DELAY
            z = self._ground_z - e.rtl_descend_alt
            if self._rtl_wait is None and abs(position[2] - z) < p.reached_altitude:
                self._rtl_wait = self._t
            if self._rtl_wait is not None and 0 <= e.rtl_land_delay <= self._t - self._rtl_wait:
                self._land_home(position)
            return Setpoint((0.0, 0.0, z), ZERO3, self._yaw)
        if math.hypot(position[0], position[1]) < p.reached_radius:
            if e is not None and self._ground_z - position[2] > e.rtl_descend_alt + p.reached_altitude:
                self._rtl_phase = 4
                return self._rtl(position)
            self._land_home(position)
        return Setpoint((0.0, 0.0, self._rtl_z), ZERO3, self._yaw, leg_start=self._rtl_leg)

    def _land_home(self, position: Vec3) -> None:
        self.mode = Mode.LAND
        self._mode_changed = True
        self._capture((0.0, 0.0, position[2]), self._yaw)
        self._events.append("home reached, landing")

    @property
    def _landing(self) -> bool:
        return self.mode is Mode.LAND or (self.mode is Mode.MISSION and self._mission_landing is not None)

    def _update_landed(self, t: float, height: float, velocity: Vec3) -> None:
        p = self.p
        speed = math.sqrt(velocity[0] ** 2 + velocity[1] ** 2 + velocity[2] ** 2)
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

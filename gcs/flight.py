"""``gcs fly``: upload a mission, arm, start it, follow it to the end, land and disarm — over MAVLink only.

The steps are the ones QGroundControl and MAVSDK take against PX4: upload (mission protocol), wait until the
vehicle reports it can arm (SYS_STATUS pre-arm bit), arm, DO_SET_MODE AUTO.MISSION, follow MISSION_CURRENT and
MISSION_ITEM_REACHED, then LAND unless the mission already ends on the ground, and wait for the disarm PX4 does
by itself after touchdown (sending one if it does not come).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from autopilot.common import vehicle_status
from autopilot.common.mission import MissionItem
from autopilot.common.modes import LandedState, Mode, px4_mode_name
from gcs import mission_transfer
from gcs.link import CommandError, Vehicle, m

ENDS_ON_GROUND = {m.MAV_CMD_NAV_LAND, m.MAV_CMD_NAV_RETURN_TO_LAUNCH}
SETTLE_S = 10.0  # wall s at most to wait for the vehicle to stop over the last waypoint before LAND
MODE_CONFIRM_S = 5.0  # wall s for a heartbeat to show an accepted mode (they come at 1 Hz)


class FlightError(RuntimeError):
    """The mission did not complete; the message says why."""


@dataclass
class FlightState:
    """What the ground station knows of the vehicle, from its messages (vehicle time in seconds since boot)."""

    total: int = 0
    armed: bool = False
    mode: Mode | None = None
    custom_mode: int = 0
    landed: LandedState = LandedState.UNDEFINED
    armable: bool = False
    current: int = 0
    completed: bool = False
    mission_mode_seen: bool = False  # a heartbeat has shown MISSION since start_mission()
    reached: dict[int, float | None] = field(default_factory=dict)
    time_s: float | None = None
    altitude_m: float | None = None
    position_ned: tuple[float, float, float] | None = None
    horizontal_speed: float | None = None
    last_heartbeat: float = 0.0
    texts: list[str] = field(default_factory=list)

    def start_mission(self) -> None:
        """Forget the progress of any earlier mission: from here on only this one's counts."""
        self.current, self.completed, self.mission_mode_seen = 0, False, False
        self.reached = {}

    def update(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            hb = vehicle_status.autopilot_heartbeat(msg)
            if hb is None:
                return
            self.last_heartbeat = time.monotonic()
            self.armed, self.custom_mode = hb.armed, hb.custom_mode
            self.mode = Mode.from_custom_mode(hb.custom_mode) if hb.autopilot == m.MAV_AUTOPILOT_PX4 else None
            self.mission_mode_seen |= self.mode is Mode.MISSION
        elif kind == "SYS_STATUS":
            self.armable = bool(vehicle_status.armable(msg))
        elif kind == "EXTENDED_SYS_STATE":
            self.landed = (
                LandedState(msg.landed_state)
                if msg.landed_state in LandedState._value2member_map_
                else (LandedState.UNDEFINED)
            )
        elif kind == "MISSION_CURRENT":
            self.current = msg.seq
            # a vehicle keeps saying COMPLETE about its previous mission until the new one runs
            if getattr(msg, "mission_state", 0) == m.MISSION_STATE_COMPLETE and self.mission_mode_seen:
                self.completed = True
        elif kind == "MISSION_ITEM_REACHED":
            self.reached.setdefault(msg.seq, self.time_s)
            if self.total and msg.seq == self.total - 1:
                self.completed = True
        elif kind in ("ATTITUDE", "ATTITUDE_QUATERNION"):
            self.time_s = msg.time_boot_ms * 1e-3
        elif kind == "GLOBAL_POSITION_INT":
            self.altitude_m = msg.relative_alt * 1e-3
        elif kind == "LOCAL_POSITION_NED":
            self.position_ned = (msg.x, msg.y, msg.z)
            self.horizontal_speed = math.hypot(msg.vx, msg.vy)
        elif kind == "STATUSTEXT":
            self.texts.append(msg.text)

    def check_link(self, timeout: float) -> None:
        """Raise FlightError once the vehicle's heartbeat has been missing for ``timeout`` s."""
        if self.last_heartbeat and time.monotonic() - self.last_heartbeat > timeout:
            raise FlightError(f"lost the vehicle: no heartbeat for {timeout:g} s")

    @property
    def mode_name(self) -> str:
        return self.mode.name if self.mode else (px4_mode_name(self.custom_mode) or f"custom {self.custom_mode}")

    def line(self) -> str:
        """One status line for the live view."""
        parts = [self.mode_name, "armed" if self.armed else "disarmed", self.landed.name.lower().replace("_", " ")]
        if self.total:
            parts.append(f"item {min(self.current, self.total - 1) + 1}/{self.total}")
        if self.altitude_m is not None:
            parts.append(f"alt {self.altitude_m:.1f} m")
        if self.time_s is not None:
            parts.append(f"t {self.time_s:.1f} s")
        return " · ".join(parts)


@dataclass
class FlightResult:
    ok: bool
    reason: str
    items: int
    reached: dict[int, float | None]
    start_time_s: float | None
    end_time_s: float | None
    wall_seconds: float
    texts: list[str]

    def _since_start(self, t: float | None) -> float | None:
        return None if t is None or self.start_time_s is None else round(t - self.start_time_s, 3)

    def as_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "reason": self.reason,
            "items": self.items,
            "reached": [
                {"seq": s, "vehicle_time_s": _round(t), "after_start_s": self._since_start(t)}
                for s, t in sorted(self.reached.items())
            ],
            "start_time_s": _round(self.start_time_s),
            "end_time_s": _round(self.end_time_s),
            "wall_seconds": round(self.wall_seconds, 3),
            "statustexts": self.texts,
        }


def _round(t: float | None) -> float | None:
    return None if t is None else round(t, 3)


class ModeWatch:
    """Follows a mode the vehicle has accepted. Heartbeats come at 1 Hz, so the mode counts as entered only once
    one shows it (within ``confirm_s``), and as left only after ``grace_s`` away from it (a last
    MISSION_ITEM_REACHED may still be on its way). With ``armed``, a disarm counts as leaving."""

    def __init__(self, st: FlightState, mode: Mode, confirm_s: float, armed: bool, grace_s: float = 0.5) -> None:
        self.st, self.mode, self.confirm_s, self.armed, self.grace_s = st, mode, confirm_s, armed, grace_s
        self.t_request = time.monotonic()
        self.seen = False
        self._off_since: float | None = None

    def left(self) -> str | None:
        """None while all is well; else what happened ("disarmed", the mode it is in now, or no confirmation)."""
        st, now = self.st, time.monotonic()
        self.seen |= st.mode is self.mode
        if not self.seen:
            if now - self.t_request > self.confirm_s:
                return f"no heartbeat shows {self.mode.name} {self.confirm_s:g} s after it was accepted"
            return None
        if st.mode is self.mode and (st.armed or not self.armed):
            self._off_since = None
            return None
        self._off_since = self._off_since or now
        if now - self._off_since <= self.grace_s:
            return None
        return "disarmed" if self.armed and not st.armed else f"switched to {st.mode_name}"


class Stage:
    """What the flight is doing now, for the live view: ``on_stage(name, done, total)``."""

    def __init__(self, callback: Callable[[str, int, int], None] | None) -> None:
        self.callback = callback or (lambda *a: None)

    def __call__(self, name: str, done: int = 0, total: int = 0) -> None:
        self.callback(name, done, total)


def fly(
    v: Vehicle,
    items: list[MissionItem],
    on_stage: Callable[[str, int, int], None] | None = None,
    mission_timeout: float = 900.0,
    link_timeout: float = 5.0,
    ready_timeout: float = 60.0,
) -> FlightResult:
    """Fly ``items`` on vehicle ``v``. Raises CommandError / MissionTransferError if the vehicle refuses a step;
    returns a FlightResult (ok False with the reason) when the flight itself does not complete.

    Timeouts are wall-clock seconds: the ground station cannot know the vehicle's clock rate.
    """
    stage = Stage(on_stage)
    st = FlightState(total=len(items))
    v.listeners.append(st.update)
    t_wall = time.monotonic()
    try:
        stage("uploading mission", 0, len(items))
        mission_transfer.upload(v, items, lambda done, n: stage("uploading mission", done, n))
        stage("waiting until the vehicle can arm")
        _wait(
            v,
            st,
            lambda: st.armable or st.armed,
            ready_timeout,
            link_timeout,
            "the vehicle did not become ready to arm (SYS_STATUS pre-arm check)",
        )
        we_armed = not st.armed
        if we_armed:
            stage("arming")
            v.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        main, sub = Mode.MISSION.value
        st.start_mission()  # before asking: a retried DO_SET_MODE must not wipe what came in meanwhile
        start = st.time_s
        try:
            v.command(m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
        except CommandError:
            if we_armed:  # do not leave it idling on the ground (a vehicle in the air refuses a plain disarm)
                try:
                    v.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 0)
                except CommandError:
                    pass
            raise
        failure = _follow(v, st, stage, mission_timeout, link_timeout)
        if failure:
            return FlightResult(
                False, failure, len(items), st.reached, start, st.time_s, time.monotonic() - t_wall, st.texts
            )
        if not any(it.command in ENDS_ON_GROUND for it in items) and st.landed != LandedState.ON_GROUND:
            # a waypoint counts as reached inside its acceptance radius: let the vehicle settle over it first,
            # as LAND comes down where the vehicle is
            stage("settling over the last waypoint", st.total, st.total)
            settle = time.monotonic() + SETTLE_S
            while time.monotonic() < settle and not (st.horizontal_speed is not None and st.horizontal_speed < 0.1):
                _pump(v, st, link_timeout)
            stage("landing", st.total, st.total)
            v.command(m.MAV_CMD_NAV_LAND)
        failure = _land(v, st, stage, mission_timeout, link_timeout)
        return FlightResult(
            not failure,
            failure or "mission completed, landed and disarmed",
            len(items),
            st.reached,
            start,
            st.time_s,
            time.monotonic() - t_wall,
            st.texts,
        )
    finally:
        v.listeners.remove(st.update)


def _pump(v: Vehicle, st: FlightState, link_timeout: float) -> None:
    v.recv([], 0.1)
    st.check_link(link_timeout)


def _wait(v: Vehicle, st: FlightState, cond: Callable[[], bool], timeout: float, link_timeout: float, why: str) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise FlightError(why + (f" (last: {st.texts[-1]})" if st.texts else ""))
        _pump(v, st, link_timeout)


def _follow(v: Vehicle, st: FlightState, stage: Stage, timeout: float, link_timeout: float) -> str | None:
    """Follow the mission to its end; the reason it stopped early, or None."""
    deadline = time.monotonic() + timeout
    watch = ModeWatch(st, Mode.MISSION, MODE_CONFIRM_S, armed=True)
    try:
        while not st.completed:
            stage(f"flying · {st.line()}", len(st.reached), st.total)
            if time.monotonic() > deadline:
                return f"mission not completed within {timeout:g} s"
            _pump(v, st, link_timeout)
            what = watch.left()
            if what is None or st.completed:
                continue
            if not watch.seen:
                return what
            return f"mission interrupted: the vehicle {what}" + (f" ({st.texts[-1]})" if st.texts else "")
    except FlightError as exc:
        return str(exc)
    stage(f"mission complete · {st.line()}", st.total, st.total)
    return None


def _land(v: Vehicle, st: FlightState, stage: Stage, timeout: float, link_timeout: float) -> str | None:
    deadline = time.monotonic() + timeout
    touchdown: float | None = None
    try:
        # disarmed is enough from a vehicle that does not report its landed state (no EXTENDED_SYS_STATE)
        while st.armed or st.landed not in (LandedState.ON_GROUND, LandedState.UNDEFINED):
            stage(f"landing · {st.line()}", st.total, st.total)
            if time.monotonic() > deadline:
                return f"not landed and disarmed within {timeout:g} s"
            _pump(v, st, link_timeout)
            if st.landed == LandedState.ON_GROUND and st.armed:
                touchdown = touchdown or time.monotonic()
                if time.monotonic() - touchdown > 10.0:  # PX4 disarms after COM_DISARM_LAND; this one did not
                    touchdown = None
                    try:
                        v.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 0)
                    except CommandError as exc:
                        return f"landed, but the vehicle did not disarm: {exc}"
    except FlightError as exc:
        return str(exc)
    stage(f"landed and disarmed · {st.line()}", st.total, st.total)
    return None

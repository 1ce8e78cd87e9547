"""``gcs attitude``: stream SET_ATTITUDE_TARGET with PX4's offboard hand-shake, and leave the vehicle in HOLD.

The hand-shake (docs/px4-compatibility.md §3): setpoints must already flow (more than 2 Hz) when OFFBOARD is
requested, and keep flowing, or the vehicle falls back after COM_OF_LOSS_T. So: stream for ``lead_in`` seconds,
arm if asked, switch to OFFBOARD, follow the profile, and on the way out (end of the profile, Ctrl-C, an error)
switch to HOLD before the stream stops.

Profile time is the vehicle's clock (ATTITUDE.time_boot_ms), so a step or a sine is what the vehicle experiences
even when a lockstep simulation runs faster than real time.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.common.modes import Mode
from autopilot.common.rotations import euler_zyx_from_quat, quat_from_euler_zyx
from gcs.flight import FlightError, FlightState, ModeWatch
from gcs.link import CommandError, Vehicle, m

log = logging.getLogger(__name__)
IGNORE_BODY_RATES = 0b111  # SET_ATTITUDE_TARGET type_mask: attitude + thrust, no rate feed-forward
AXES = ("roll", "pitch", "yaw")


@dataclass(frozen=True)
class AttitudeProfile:
    """Angles in degrees, thrust normalised (0-1, PX4's collective thrust); ``yaw`` None = the current heading.

    ``fixed``: constant. ``step``: ``amplitude`` added to ``axis`` during the first half of every ``period``
    (a square wave of steps up and down). ``sine``: ``amplitude`` · sin(2π t / ``period``) added to ``axis``.
    """

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float | None = None
    thrust: float = 0.5
    kind: str = "fixed"
    axis: str = "roll"
    amplitude: float = 5.0
    period: float = 4.0

    def __post_init__(self) -> None:
        values = [self.roll, self.pitch, self.thrust, self.amplitude, self.period]
        if self.yaw is not None:
            values.append(self.yaw)
        if not all(math.isfinite(x) for x in values):
            raise ValueError("attitude profile values must be finite numbers")
        if self.kind not in ("fixed", "step", "sine"):
            raise ValueError(f"unknown profile {self.kind!r} (fixed, step, sine)")
        if self.axis not in AXES:
            raise ValueError(f"unknown axis {self.axis!r} (roll, pitch, yaw)")
        if not 0.0 <= self.thrust <= 1.0:
            raise ValueError("thrust must be in [0, 1]")
        if not self.period > 0:
            raise ValueError("period must be positive")
        if abs(self.roll) > 80 or abs(self.pitch) > 80 or (self.kind != "fixed" and abs(self.amplitude) > 80):
            raise ValueError("roll, pitch and amplitude must stay within ±80°")

    def at(self, t: float, yaw0: float = 0.0) -> tuple[float, float, float, float]:
        """(roll, pitch, yaw) in degrees and thrust at profile time ``t`` s; ``yaw0`` replaces a None yaw."""
        angles = {"roll": self.roll, "pitch": self.pitch, "yaw": yaw0 if self.yaw is None else self.yaw}
        if self.kind == "step":
            angles[self.axis] += self.amplitude if (t % self.period) < 0.5 * self.period else 0.0
        elif self.kind == "sine":
            angles[self.axis] += self.amplitude * math.sin(2.0 * math.pi * t / self.period)
        return angles["roll"], angles["pitch"], angles["yaw"], self.thrust


def send_target(v: Vehicle, roll: float, pitch: float, yaw: float, thrust: float, time_boot_ms: int = 0) -> None:
    q = quat_from_euler_zyx(math.radians(roll), math.radians(pitch), math.radians(yaw))
    v.conn.mav.set_attitude_target_send(
        time_boot_ms & 0xFFFFFFFF, v.sysid, v.compid, IGNORE_BODY_RATES, list(q), 0.0, 0.0, 0.0, thrust
    )


def _set_mode(v: Vehicle, mode: Mode) -> None:
    main, sub = mode.value
    v.command(m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)


class _Stream:
    """Sends the profile's setpoint whenever one is due; ticked by every wait on the link, so the stream keeps
    its rate while a command waits for its ACK (PX4 leaves OFFBOARD after COM_OF_LOSS_T without setpoints)."""

    def __init__(self, v: Vehicle, profile: AttitudeProfile, yaw0: float, rate: float, st: FlightState) -> None:
        self.v, self.profile, self.yaw0, self.period, self.st = v, profile, yaw0, 1.0 / rate, st
        self.t0: float | None = None  # vehicle time at which the profile starts (None: hold its first value)
        self.next = 0.0
        self.setpoint = profile.at(0.0, yaw0)

    @property
    def flown(self) -> float:
        return 0.0 if self.t0 is None or self.st.time_s is None else max(0.0, self.st.time_s - self.t0)

    def __call__(self) -> None:
        now = time.monotonic()
        if now < self.next:
            return
        self.next = max(self.next + self.period, now)
        self.setpoint = self.profile.at(self.flown, self.yaw0)
        send_target(self.v, *self.setpoint, time_boot_ms=round((self.st.time_s or 0.0) * 1000))


def stream(
    v: Vehicle,
    profile: AttitudeProfile,
    duration: float | None = None,
    rate: float = 50.0,
    arm: bool = False,
    lead_in: float = 1.0,
    on_tick: Callable[[float, tuple[float, float, float, float], FlightState], None] | None = None,
    link_timeout: float = 5.0,
    status: dict | None = None,
) -> float:
    """Fly ``profile`` in OFFBOARD for ``duration`` s of vehicle time (None: until Ctrl-C); the vehicle is left
    in HOLD whatever happens once OFFBOARD was entered. Returns the profile time flown. Raises FlightError if
    the vehicle is not armed (and ``arm`` is off), leaves OFFBOARD by itself or goes silent; CommandError if it
    refuses a command."""
    st = FlightState()
    status = {} if status is None else status
    status["hold"] = None  # None: OFFBOARD never entered; True: left in HOLD; False: HOLD refused
    v.listeners.append(st.update)
    try:
        if v.recv(["HEARTBEAT"], 3.0) is None:
            raise FlightError("the vehicle sends no HEARTBEAT")
        att = v.recv(["ATTITUDE_QUATERNION", "ATTITUDE"], 3.0)
        if att is None:
            raise FlightError("the vehicle sends no ATTITUDE: cannot hold its heading")
        if att.get_type() == "ATTITUDE":
            yaw0 = math.degrees(att.yaw)
        else:
            yaw0 = math.degrees(euler_zyx_from_quat((att.q1, att.q2, att.q3, att.q4))[2])
        sender = _Stream(v, profile, yaw0, rate, st)
        v.tickers.append(sender)
        try:
            return _offboard(v, st, sender, duration, arm, lead_in, on_tick, link_timeout, status)
        finally:
            v.tickers.remove(sender)
    finally:
        v.listeners.remove(st.update)


def _offboard(
    v: Vehicle,
    st: FlightState,
    sender: _Stream,
    duration: float | None,
    arm: bool,
    lead_in: float,
    on_tick,
    link_timeout: float,
    status: dict,
) -> float:
    v.recv([], lead_in)  # the stream must exist before OFFBOARD is asked for
    we_armed = False
    if not st.armed:
        if not arm:
            raise FlightError("the vehicle is disarmed: take off first (python -m gcs takeoff) or pass --arm")
        v.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        we_armed = True
    entered = True  # from the request on: its ACK may be the part that got lost
    try:
        try:
            _set_mode(v, Mode.OFFBOARD)
        except CommandError as exc:
            entered = exc.result is None  # no answer: it may have switched, so HOLD is still asked for
            if we_armed and not entered:  # refused: do not leave it armed on the ground
                try:
                    v.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 0)
                except CommandError:
                    pass
            raise
        watch = ModeWatch(st, Mode.OFFBOARD, 3.0, armed=False)
        while duration is None or sender.flown < duration:
            v.recv([], sender.period)
            st.check_link(link_timeout)
            if on_tick:
                on_tick(sender.flown, sender.setpoint, st)
            what = watch.left()
            if watch.seen and sender.t0 is None and st.time_s is not None:
                sender.t0 = st.time_s  # the profile starts once the vehicle flies it
            if what is None:
                continue
            if not watch.seen:
                raise FlightError(what)
            entered = False  # the vehicle chose its own mode: do not override it
            raise FlightError(
                f"the vehicle left OFFBOARD: now {st.mode_name}" + (f" ({st.texts[-1]})" if st.texts else "")
            )
    except BaseException:
        if entered:
            try:
                _set_mode(v, Mode.HOLD)
                status["hold"] = True
            except CommandError as exc:  # the original error says more (a lost vehicle cannot answer)
                status["hold"] = False
                log.warning("HOLD after the attitude stream failed: %s", exc)
        raise
    _set_mode(v, Mode.HOLD)
    status["hold"] = True
    return sender.flown

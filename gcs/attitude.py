"""``gcs attitude``: stream SET_ATTITUDE_TARGET with PX4's offboard hand-shake, and leave the vehicle in HOLD.

The hand-shake (mavlink-compat, PX4 offboard): setpoints must already flow (more than 2 Hz) when OFFBOARD is
requested, and keep flowing, or the vehicle falls back after COM_OF_LOSS_T. So: stream for ``lead_in`` seconds,
arm if asked, switch to OFFBOARD, follow the profile, and on the way out (end of the profile, Ctrl-C, an error)
switch to HOLD before the stream stops.

Profile time is the vehicle's clock (ATTITUDE.time_boot_ms), so a step or a sine is what the vehicle experiences
even when a lockstep simulation runs faster than real time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.control.rotations import euler_zyx_from_quat, quat_from_euler_zyx
from autopilot.modes import Mode
from gcs.flight import FlightError, FlightState
from gcs.link import Vehicle, m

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
    v.conn.mav.set_attitude_target_send(time_boot_ms & 0xFFFFFFFF, v.sysid, v.compid, IGNORE_BODY_RATES, list(q),
                                        0.0, 0.0, 0.0, thrust)  # fmt: skip


def _set_mode(v: Vehicle, mode: Mode) -> None:
    main, sub = mode.value
    v.command(m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)


def stream(
    v: Vehicle,
    profile: AttitudeProfile,
    duration: float | None = None,
    rate: float = 50.0,
    arm: bool = False,
    lead_in: float = 1.0,
    on_tick: Callable[[float, tuple[float, float, float, float], FlightState], None] | None = None,
) -> float:
    """Fly ``profile`` in OFFBOARD for ``duration`` s of vehicle time (None: until Ctrl-C); the vehicle is left
    in HOLD whatever happens once OFFBOARD was entered. Returns the profile time flown. Raises FlightError if
    the vehicle is not armed (and ``arm`` is off) or leaves OFFBOARD by itself, CommandError if it refuses."""
    st = FlightState()
    v.listeners.append(st.update)
    period = 1.0 / rate
    try:
        att = v.recv(["ATTITUDE_QUATERNION", "ATTITUDE"], 3.0)
        if att is None:
            raise FlightError("the vehicle sends no ATTITUDE: cannot hold its heading")
        if att.get_type() == "ATTITUDE":
            yaw0 = math.degrees(att.yaw)
        else:
            yaw0 = math.degrees(euler_zyx_from_quat((att.q1, att.q2, att.q3, att.q4))[2])
        first = profile.at(0.0, yaw0)
        t_end = time.monotonic() + lead_in
        while time.monotonic() < t_end:  # the stream must exist before OFFBOARD is asked for
            send_target(v, *first)
            v.recv([], period)
        if not st.armed:
            if not arm:
                raise FlightError("the vehicle is disarmed: take off first (python -m gcs takeoff) or pass --arm")
            v.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        send_target(v, *first)
        _set_mode(v, Mode.OFFBOARD)
        entered, seen_offboard, t_request = True, False, time.monotonic()
        t0 = st.time_s
        flown = 0.0
        off_since: float | None = None
        next_send = time.monotonic()
        try:
            while duration is None or flown < duration:
                now = time.monotonic()
                if now >= next_send:
                    sp = profile.at(flown, yaw0)
                    send_target(v, *sp, time_boot_ms=round((st.time_s or 0.0) * 1000))
                    next_send = max(next_send + period, now)
                    if on_tick:
                        on_tick(flown, sp, st)
                v.recv([], max(0.0, next_send - time.monotonic()))
                if st.time_s is not None:
                    t0 = st.time_s if t0 is None else t0
                    flown = st.time_s - t0
                # heartbeats come at 1 Hz: judge the mode only once one has shown OFFBOARD
                seen_offboard |= st.mode is Mode.OFFBOARD
                if st.mode is Mode.OFFBOARD or not seen_offboard:
                    off_since = None
                    if not seen_offboard and time.monotonic() - t_request > 3.0:
                        raise FlightError("no heartbeat shows OFFBOARD 3 s after it was accepted")
                else:
                    off_since = off_since or time.monotonic()
                    if time.monotonic() - off_since > 0.5:
                        entered = False  # the vehicle chose its own mode: do not override it
                        raise FlightError(f"the vehicle left OFFBOARD: now {st.mode_name}" +
                                          (f" ({st.texts[-1]})" if st.texts else ""))  # fmt: skip
        finally:
            if entered:
                _set_mode(v, Mode.HOLD)
        return flown
    finally:
        v.listeners.remove(st.update)

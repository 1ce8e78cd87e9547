"""The failsafes that follow a failure, PX4's way, on simulated time: what the vehicle does when the GPS goes, the
battery runs low, or the attitude gets away from it.

Each check is stateful (it must hold for PX4's delay before it acts) and returns at most one reaction per step; the
flight controller applies it through the commander. docs/px4-compatibility.md §9 tables every failure, its
reaction and the PX4 parameter (with PX4 SITL's default) that selects it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.commander import SEVERITY_CRITICAL, SEVERITY_INFO, SEVERITY_WARNING
from autopilot.common.modes import Mode
from autopilot.paramspec import circuit_breaker, px4, scaled

# COM_LOW_BAT_ACT (PX4 numbering)
LOW_BAT_WARN, LOW_BAT_LAND, LOW_BAT_RETURN_THEN_LAND = 0, 2, 3
TERMINATE = "terminate"  # flight termination: motors off, the vehicle falls (PX4's lockdown)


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


class Reaction(NamedTuple):
    mode: Mode | str | None  # the mode to switch to, TERMINATE, or None (a warning only)
    text: str
    severity: int


class VehicleView(NamedTuple):
    """What the checks look at, each step."""

    t: float  # simulated time, s
    armed: bool
    airborne: bool
    mode: Mode
    gps_healthy: bool
    battery_remaining: float  # 0..1, as reported
    roll: float  # rad
    pitch: float  # rad


_BATTERY_LEVELS = ("low", "critical", "emergency")


class Failsafes:
    def __init__(self, p: FailsafeParams) -> None:
        self.p = p
        self._gps_lost_since: float | None = None
        self._t = 0.0
        self._position_failsafe = False
        self._battery_level = 0  # 0 ok, 1 low, 2 critical, 3 emergency (warned once each)
        self._roll_since: float | None = None
        self._pitch_since: float | None = None
        self.control_lost = False

    @property
    def position_valid(self) -> bool:
        """PX4's horizontal local-position validity: the GPS healthy, or lost for less than the dead-reckoning time
        (EKF2_NOAID_TOUT). Without it nothing may steer by the horizontal estimate (PX4's Descend)."""
        return self._gps_lost_since is None or self._t - self._gps_lost_since < self.p.position_loss_delay

    def update(self, v: VehicleView) -> list[Reaction]:
        self._t = v.t
        out: list[Reaction] = []
        out += self._position(v)
        out += self._battery(v)
        out += self._attitude(v)
        return out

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
        if not (v.armed and v.airborne and (v.mode.needs_position or v.mode is Mode.OFFBOARD)):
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
        name = _BATTERY_LEVELS[level - 1]
        text = ("Low battery", "Critical battery", "Emergency battery level")[level - 1] + f" ({r * 100:.0f} %)"
        act = p.low_battery_action
        mode: Mode | None = None
        if v.armed and v.airborne:
            if level == 3 and act in (LOW_BAT_LAND, LOW_BAT_RETURN_THEN_LAND):
                mode = Mode.LAND
            elif level == 2 and act == LOW_BAT_LAND:
                mode = Mode.LAND
            elif level == 2 and act == LOW_BAT_RETURN_THEN_LAND:
                mode = Mode.RTL
        out = [Reaction(None, text, SEVERITY_CRITICAL if level >= 2 else SEVERITY_WARNING)]
        if mode is not None and not (mode is v.mode or (mode is Mode.RTL and v.mode is Mode.LAND)):
            # (already there: PX4 turns RTL into a warning while landing)
            verb = "landing" if mode is Mode.LAND else "returning"
            out.append(Reaction(mode, f"Failsafe activated: {name} battery, {verb}", SEVERITY_CRITICAL))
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
        lost = (self._roll_since is not None and v.t - self._roll_since >= p.fd_roll_time) or (
            self._pitch_since is not None and v.t - self._pitch_since >= p.fd_pitch_time
        )
        if not lost:
            return []
        self.control_lost = True
        axis = "roll" if self._roll_since is not None and v.t - self._roll_since >= p.fd_roll_time else "pitch"
        text = f"Preflight Fail: Attitude failure ({axis})"
        if p.flight_termination:
            return [Reaction(TERMINATE, text + ": flight termination", SEVERITY_CRITICAL)]
        return [Reaction(None, text, SEVERITY_CRITICAL)]  # PX4's default: warn only (CBRK_FLIGHTTERM = 121212)

    def imu_lost(self, v: VehicleView, name: str) -> list[Reaction]:
        """Gyro or accelerometer gone on this single-IMU vehicle: no angular rate or attitude to fly on, so PX4's
        fallback chain ends in termination whatever CBRK_FLIGHTTERM says."""
        if not (v.armed and v.airborne):
            return []
        return [Reaction(TERMINATE, f"Failsafe activated: {name} lost, flight termination", SEVERITY_CRITICAL)]

    def reset(self) -> None:
        """On arming: a new flight starts with a clean slate (the battery keeps its level)."""
        self._position_failsafe = False
        self._gps_lost_since = None
        self._roll_since = self._pitch_since = None
        self.control_lost = False

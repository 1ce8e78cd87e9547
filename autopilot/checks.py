"""The arming checks and the mode requirements: one table each, asked by ``arm``, by ``set_mode`` and by what the
vehicle reports (SYS_STATUS's pre-arm bit, MAVSDK's ``health.is_armable``), so that what it reports is what it does.

PX4 keeps one list of health and arming checks (commander/HealthAndArmingChecks) and one table of what each mode
needs (commander/ModeUtil/mode_requirements.cpp); these are the same two ideas for the modes and failures this
vehicle has. Each check is a pure function of one :class:`VehicleFacts` value that returns why it refuses, or None.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.common.modes import LandedState, Mode
from autopilot.control.attitude_sticks import throttle_above_centre, throttle_low
from autopilot.control.sticks import Sticks


class VehicleFacts(NamedTuple):
    """What the checks look at: one snapshot the flight controller takes when it is asked."""

    landed: LandedState
    flying: bool  # armed and the land detector has seen it leave the ground
    position_valid: bool  # the horizontal position may be steered by (Failsafes.position_valid)
    manual_present: bool  # manual control input exists and has not timed out
    mission_loaded: bool
    offboard_present: bool  # a fresh offboard setpoint stream exists
    # the flight controller's part (the commander's own mode checks leave them at their defaults)
    has_state: bool = True  # a state estimate exists
    failsafe: str | None = None  # the simulator-link failsafe's reason, while it is active
    failed_sensor: str | None = None  # the first sensor judged failed (its name), if any
    fence_breach: str | None = None  # why the vehicle is outside the geofence while GF_ACTION enforces it
    throttle: float | None = None  # the zero-centred throttle stick while manual control is present
    arm_throttle: str = ""  # what the mode asks of it for arming (Requirements.arm_throttle)


@dataclass(frozen=True)
class Requirements:
    """What a mode needs before it may be entered (PX4's mode_req_* flags)."""

    position: bool = False  # mode_req_local_position / _global_position
    manual_control: bool = False  # mode_req_manual_control
    flying: bool = False  # only in the air (DO_ORBIT, FOLLOW_TARGET)
    mission: bool = False  # mode_req_mission
    offboard_signal: bool = False  # mode_req_offboard_signal
    arm_throttle: str = ""  # arming in this mode needs the throttle ARM_THROTTLE_LOW or not above the centre


ARM_THROTTLE_LOW, ARM_THROTTLE_CENTRE = "low", "centre"
Check = Callable[[VehicleFacts], "str | None"]


def _no_state(f: VehicleFacts) -> str | None:
    return None if f.has_state else "no state estimate yet"


def _failsafe(f: VehicleFacts) -> str | None:
    return f.failsafe


def _sensor(f: VehicleFacts) -> str | None:
    return f"{f.failed_sensor} failure" if f.failed_sensor else None


def _fence(f: VehicleFacts) -> str | None:
    return "vehicle outside geofence" if f.fence_breach is not None else None  # PX4's geofence arming check


def _ground(f: VehicleFacts) -> str | None:
    return None if f.landed is LandedState.ON_GROUND else "not on the ground"


def _throttle(f: VehicleFacts) -> str | None:
    """PX4 Commander::arm in a manual mode, unless the manual control signal is lost: the throttle must be low
    where it sets the collective (STABILIZED, ACRO), not above the centre where it sets a climb rate."""
    if f.throttle is None:
        return None
    s = Sticks(0.0, 0.0, f.throttle, 0.0)
    if f.arm_throttle == ARM_THROTTLE_LOW and not throttle_low(s):
        return "high throttle"
    if f.arm_throttle == ARM_THROTTLE_CENTRE and throttle_above_centre(s):
        return "throttle above center"
    return None


# (check, force overrides it), in the order the first refusal is reported
ARMING_CHECKS: tuple[tuple[Check, bool], ...] = (
    (_no_state, False),
    (_failsafe, True),
    (_sensor, True),
    (_fence, True),
    (_ground, True),
    (_throttle, True),
)


def arming_refusal(f: VehicleFacts, force: bool = False) -> str | None:
    """Why a disarmed vehicle may not arm ("arming refused: ..."), or None when it may: SYS_STATUS's pre-arm bit
    is set exactly when this is None without ``force``."""
    for check, forceable in ARMING_CHECKS:
        why = None if force and forceable else check(f)
        if why is not None:
            return f"arming refused: {why}"
    return None


def mode_refusal(mode: Mode, req: Requirements, f: VehicleFacts) -> str | None:
    """Why ``mode`` may not be entered now, or None; the texts are what a ground station shows (STATUSTEXT)."""
    if req.mission and not f.mission_loaded:
        return "mission mode refused: no mission"
    if req.offboard_signal and not f.offboard_present:
        return "offboard refused: no setpoint stream"
    if req.flying and not f.flying:
        return f"{mode.name.lower().replace('_', ' ')} refused: not flying"
    if req.manual_control and not f.manual_present:
        return f"{mode.name} refused: No manual control input"  # PX4's check_modes_manual_control
    if req.position and not f.position_valid:  # PX4 denies a mode whose requirements are not met
        return f"{mode.name} refused: no global position"
    return None

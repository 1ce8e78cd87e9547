"""The one table of flight modes: each :class:`Mode` → its task class, what it requires before it may be entered
(PX4 ModeUtil/mode_requirements.cpp for a multicopter) and whether it shapes its own setpoints.

Adding a mode is one task module in this folder and one row here (docs/architecture.md §7).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from autopilot.checks import ARM_THROTTLE_CENTRE, ARM_THROTTLE_LOW, Requirements
from autopilot.common.modes import Mode
from autopilot.modes.attitude import AcroTask, StabilizedTask
from autopilot.modes.base import Task
from autopilot.modes.follow_target import FollowTargetTask
from autopilot.modes.hold import HoldTask
from autopilot.modes.land import LandTask
from autopilot.modes.manual import AltitudeTask, PositionTask
from autopilot.modes.mission import MissionTask
from autopilot.modes.offboard import OffboardTask
from autopilot.modes.orbit import OrbitTask
from autopilot.modes.rtl import RtlTask
from autopilot.modes.takeoff import TakeoffTask


@dataclass(frozen=True)
class ModeSpec:
    task: type[Task]
    requires: Requirements = field(default_factory=Requirements)
    # its task shapes speed and acceleration itself (and feeds the acceleration forward), so PX4's auto-mode
    # envelope does not shape it again
    own_shaping: bool = False


# LAND requires no position: without one it is flown as PX4's Descend
POSITION = Requirements(position=True)
# the stick modes: arming needs the throttle not above the centre where it sets a climb rate, low where it sets the
# collective (PX4 Commander::arm)
CLIMB_RATE_STICKS = Requirements(manual_control=True, arm_throttle=ARM_THROTTLE_CENTRE)
ATTITUDE_STICKS = Requirements(manual_control=True, arm_throttle=ARM_THROTTLE_LOW)
MODES: dict[Mode, ModeSpec] = {
    Mode.HOLD: ModeSpec(HoldTask, POSITION),
    Mode.TAKEOFF: ModeSpec(TakeoffTask, POSITION),
    Mode.MISSION: ModeSpec(MissionTask, Requirements(position=True, mission=True)),
    Mode.RTL: ModeSpec(RtlTask, POSITION),
    Mode.LAND: ModeSpec(LandTask),
    Mode.OFFBOARD: ModeSpec(OffboardTask, Requirements(offboard_signal=True)),
    Mode.ORBIT: ModeSpec(OrbitTask, Requirements(position=True, flying=True), own_shaping=True),
    Mode.FOLLOW_TARGET: ModeSpec(FollowTargetTask, Requirements(position=True, flying=True), own_shaping=True),
    Mode.POSCTL: ModeSpec(PositionTask, replace(CLIMB_RATE_STICKS, position=True), own_shaping=True),
    Mode.ALTCTL: ModeSpec(AltitudeTask, CLIMB_RATE_STICKS, own_shaping=True),
    Mode.STABILIZED: ModeSpec(StabilizedTask, ATTITUDE_STICKS),
    Mode.MANUAL: ModeSpec(StabilizedTask, ATTITUDE_STICKS),
    Mode.ACRO: ModeSpec(AcroTask, ATTITUDE_STICKS),
}


def spec(mode: Mode) -> ModeSpec:
    return MODES[mode]

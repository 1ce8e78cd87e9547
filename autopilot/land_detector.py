"""The land detector (PX4's land_detector module, for a multicopter): on the ground when low and slow for a while.

It reports one :class:`Landing` per step; the commander turns a touchdown into "landed" and, after
COM_DISARM_LAND, into the disarm.
"""

from __future__ import annotations

import enum
import math

from autopilot.common.linalg3 import Vec3


class Landing(enum.Enum):
    FLYING = enum.auto()  # not near the ground (or not long enough)
    TOUCHDOWN = enum.auto()  # on the ground for the first step after flying
    ON_GROUND = enum.auto()  # on the ground; ``ground_time`` says for how long


class LandDetector:
    def __init__(self) -> None:
        self.airborne = False  # left the ground since the last reset (arming)
        self.since: float | None = None  # when it came near the ground

    def reset(self) -> None:
        self.since = None
        self.airborne = False

    def update(
        self,
        t: float,
        height: float,
        velocity: Vec3,
        horizontal_valid: bool,
        altitude: float,
        speed_limit: float,
        time: float,
    ) -> Landing:
        """``height`` above the take-off point; near the ground is below ``altitude`` m at under ``speed_limit``
        m/s, for ``time`` s. PX4 ignores the horizontal velocity while it is not valid (a dead-reckoned one
        drifts)."""
        vxy2 = velocity[0] ** 2 + velocity[1] ** 2 if horizontal_valid else 0.0
        speed = math.sqrt(vxy2 + velocity[2] ** 2)
        if height > altitude:
            self.airborne = True
        if not (height < altitude and speed < speed_limit):
            self.since = None
            return Landing.FLYING
        if self.since is None:
            self.since = t
        if t - self.since < time:
            return Landing.FLYING
        was_airborne, self.airborne = self.airborne, False
        return Landing.TOUCHDOWN if was_airborne else Landing.ON_GROUND

    def ground_time(self, t: float) -> float:
        return t - self.since if self.since is not None else 0.0

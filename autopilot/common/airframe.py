"""The quadrotor's physical description: the single home of every vehicle number (docs/vehicle-model.md §1–2).

The simulator's plant and the flight controller's model each hold an :class:`Airframe`. They are equal by default;
a scenario may give the plant a different one to test model uncertainty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

from autopilot.common.compiled import python_class
from autopilot.common.geo import GRAVITY
from autopilot.common.linalg3 import Vec3
from autopilot.common.scenario_file import table_fields


@python_class
@dataclass(frozen=True)
class Airframe:
    mass: float = 1.0  # kg (paper)
    inertia: Vec3 = (0.015, 0.015, 0.02)  # diagonal of J_B, kg m² (paper; IMAV-M's file has Izz 0.03)
    arm_length: float = 0.25  # m, centre to rotor
    arm_half_angle_deg: float = 45.0  # X frame: rotors at ±45° from the body x axis
    kf: float = 1.2838e-5  # thrust coefficient, N/(rad/s)²
    kt: float = 3.0811e-7  # rotor drag torque coefficient, N m/(rad/s)²
    omega_max: float = 906.66  # rad/s, rotor speed at full command
    motor_time_constant: float = 0.01  # s, first-order motor lag (km = 1)
    rotor_thrust_min: float = 0.25  # N, allocator's per-rotor clip
    rotor_thrust_max: float = 4.65  # N
    gravity: float = GRAVITY  # m/s²

    def __post_init__(self) -> None:
        if not (self.mass > 0 and all(j > 0 for j in self.inertia)):
            raise ValueError("mass and inertia must be positive")
        if not 0.0 < self.arm_half_angle_deg < 90.0:
            # δ = 0 makes the mixer singular (an IMAV-M pitfall, docs/vehicle-model.md §5).
            raise ValueError("arm_half_angle_deg must be in (0, 90)")
        if not 0.0 <= self.rotor_thrust_min < self.rotor_thrust_max <= self.kf * self.omega_max**2:
            raise ValueError("rotor thrust limits must satisfy 0 ≤ min < max ≤ kf ω_max²")

    @cached_property
    def yaw_moment_ratio(self) -> float:
        """k = kt / kf, m: yaw torque per newton of rotor thrust."""
        return self.kt / self.kf

    @cached_property
    def arm_x(self) -> float:
        return self.arm_length * math.cos(math.radians(self.arm_half_angle_deg))

    @cached_property
    def arm_y(self) -> float:
        return self.arm_length * math.sin(math.radians(self.arm_half_angle_deg))

    @property
    def hover_thrust(self) -> float:
        """Collective thrust that balances weight, N."""
        return self.mass * self.gravity

    @property
    def max_collective_thrust(self) -> float:
        """Normalised thrust 1.0 (docs/conventions.md, Thrust: 4 × the allocator's per-rotor maximum)."""
        return 4.0 * self.rotor_thrust_max

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Airframe:
        return replace(cls(), **table_fields(cls, data))


__all__ = ["Airframe"]

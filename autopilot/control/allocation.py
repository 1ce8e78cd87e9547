"""Allocation for the X quadrotor: the wrench the controller wants → per-motor speed commands, clipped.

It inverts the mixer geometry of autopilot/common/mixer.py (the one the plant integrates with) and clips each
rotor to its thrust limits.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.common.airframe import Airframe
from autopilot.common.linalg3 import Vec3
from autopilot.common.mixer import Rotors, thrusts_from_wrench


class Allocation(NamedTuple):
    """Result of allocating a wrench: per-motor normalised speed commands and whether any rotor was clipped."""

    commands: Rotors  # ω_cmd / ω_max in [0, 1], PX4 order
    thrusts: Rotors  # clipped rotor thrusts, N
    saturated: bool


def allocate(af: Airframe, thrust: float, torque: Vec3) -> Allocation:
    """f̄ = G⁻¹ [F̄; T̄], each rotor clipped to its thrust limits, ω̄ = sqrt(f̄ / kf) (docs/vehicle-model.md §2)."""
    lo, hi = af.rotor_thrust_min, af.rotor_thrust_max
    f1, f2, f3, f4 = raw = thrusts_from_wrench(af, thrust, torque)
    # linalg3.clip written out (every control step)
    c1 = lo if f1 < lo else (hi if f1 > hi else f1)
    c2 = lo if f2 < lo else (hi if f2 > hi else f2)
    c3 = lo if f3 < lo else (hi if f3 > hi else f3)
    c4 = lo if f4 < lo else (hi if f4 > hi else f4)
    inv = 1.0 / (math.sqrt(af.kf) * af.omega_max)
    sqrt = math.sqrt
    clipped = (c1, c2, c3, c4)
    return Allocation((sqrt(c1) * inv, sqrt(c2) * inv, sqrt(c3) * inv, sqrt(c4) * inv), clipped, clipped != raw)


def max_torque(af: Airframe) -> Vec3:
    """Largest torque per axis the X frame delivers within the rotor thrust limits (at mid collective)."""
    span = 2.0 * (af.rotor_thrust_max - af.rotor_thrust_min)
    return (af.arm_y * span, af.arm_x * span, af.yaw_moment_ratio * span)

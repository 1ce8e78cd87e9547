"""External disturbance force (world NED) and torque (body FRD), held over each step.

IMAV-M's bounded uniform disturbance is redrawn every step; constant, step and sinusoidal terms add "unknown bound"
tests (paper §2.3: |d_i| ≤ L_i with L_i unknown).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.common.compiled import python_class
from autopilot.common.linalg3 import ZERO3, Vec3
from sim.noise import NoiseStream


@python_class
@dataclass(frozen=True)
class DisturbanceParams:
    uniform_force: Vec3 = (0.02, 0.02, 0.02)  # N, ± bound per axis (IMAV-M)
    uniform_torque: Vec3 = (0.003, 0.003, 0.003)  # N m, ± bound per axis (IMAV-M)
    constant_force: Vec3 = ZERO3
    constant_torque: Vec3 = ZERO3
    step_time: float = math.inf  # s, when the step terms switch on
    step_force: Vec3 = ZERO3
    step_torque: Vec3 = ZERO3
    sine_force: Vec3 = ZERO3  # amplitude, N
    sine_torque: Vec3 = ZERO3  # amplitude, N m
    sine_frequency: float = 0.5  # Hz
    sine_phase: float = 0.0  # rad

    @classmethod
    def none(cls) -> DisturbanceParams:
        return cls(uniform_force=ZERO3, uniform_torque=ZERO3)


class Disturbances:
    def __init__(self, p: DisturbanceParams, seed: int) -> None:
        self.p = p
        self._deterministic = any(
            any(v)
            for v in (p.constant_force, p.constant_torque, p.step_force, p.step_torque, p.sine_force, p.sine_torque)
        )
        self._force = NoiseStream(f"{seed}/disturbance_force", p.uniform_force, "uniform")
        self._torque = NoiseStream(f"{seed}/disturbance_torque", p.uniform_torque, "uniform")

    def sample(self, t: float) -> tuple[Vec3, Vec3]:
        """(force, torque) for the step starting at time t."""
        if not self._deterministic:
            return self._force.next(), self._torque.next()
        p = self.p
        f = list(self._force.next())
        m = list(self._torque.next())
        s = math.sin(2.0 * math.pi * p.sine_frequency * t + p.sine_phase)
        on = t >= p.step_time
        for i in range(3):
            f[i] += p.constant_force[i] + s * p.sine_force[i] + (p.step_force[i] if on else 0.0)
            m[i] += p.constant_torque[i] + s * p.sine_torque[i] + (p.step_torque[i] if on else 0.0)
        return (f[0], f[1], f[2]), (m[0], m[1], m[2])

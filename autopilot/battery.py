"""A simple battery model for telemetry: a 4S pack drained by the thrust the controller commands.

Current grows with thrust^1.5 (momentum theory: power ∝ thrust^1.5); the open-circuit voltage falls linearly
from 4.2 to 3.5 V per cell with the charge used, less the drop across the internal resistance. It runs on
simulated time.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BatteryParams:
    cells: int = 4
    capacity_mah: float = 5000.0
    hover_current: float = 12.0  # A at hover thrust
    idle_current: float = 0.5  # A, electronics
    resistance: float = 0.02  # Ω, whole pack


class Battery:
    def __init__(self, p: BatteryParams = BatteryParams()) -> None:
        self.p = p
        self.used_mah = 0.0
        self.current = p.idle_current
        self.wrong: float | None = None  # an injected ``battery wrong``: the charge reported instead of the model's

    def update(self, thrust_ratio: float, dt: float) -> None:
        """``thrust_ratio``: commanded collective over hover thrust (0 when disarmed)."""
        p = self.p
        self.current = p.idle_current + p.hover_current * max(0.0, thrust_ratio) ** 1.5
        self.used_mah += self.current * dt / 3.6

    @property
    def remaining(self) -> float:
        if self.wrong is not None:
            return self.wrong
        return max(0.0, 1.0 - self.used_mah / self.p.capacity_mah)

    @property
    def voltage(self) -> float:
        p = self.p
        return p.cells * (3.5 + 0.7 * self.remaining) - p.resistance * self.current

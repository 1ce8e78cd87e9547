"""The battery: PX4's SITL battery simulator (v1.16 semantics) on a 4S pack drained by the commanded thrust.

Two models of the charge, chosen by SIM_BAT_ENABLE as PX4 v1.16's battery_simulator module does:

- **enabled** (PX4's default): the charge falls linearly from 100 % to 0 % in SIM_BAT_DRAIN seconds of simulated
  time while armed, never below SIM_BAT_MIN_PCT, and is full again as soon as the vehicle is disarmed, so a
  ground station can exercise the low-battery warnings and failsafes within a minute.
- **disabled**: the charge is what the thrust drew (PX4 then expects the battery from outside the flight stack;
  here it is the pack model below).

Either way the current grows with thrust^1.5 (momentum theory: power ∝ thrust^1.5) and the voltage is the
open-circuit voltage, linear from 4.2 to 3.5 V per cell in the charge, less the drop across the internal
resistance. PX4 main replaced SIM_BAT_DRAIN by current-based draining; this keeps v1.16's time-based drain
(docs/vehicle-model.md §11).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from autopilot.common.compiled import python_class
from autopilot.paramspec import px4


@python_class
@dataclass(frozen=True)
class BatteryParams:
    cells: int = 4
    capacity_mah: float = 5000.0
    hover_current: float = 12.0  # A at hover thrust
    idle_current: float = 0.5  # A, electronics
    resistance: float = 0.02  # Ω, whole pack
    # PX4 v1.16's battery_simulator parameters, with its defaults and ranges
    sim_enable: bool = px4(True, "SIM_BAT_ENABLE", doc="simulated battery: 1 drains by time, 0 by thrust")
    sim_drain: float = px4(60.0, "SIM_BAT_DRAIN", 1.0, 86400.0, "s", "time from full to empty while armed")
    sim_min_pct: float = px4(50.0, "SIM_BAT_MIN_PCT", 0.0, 100.0, "%", "charge the simulated battery stops at")


class Battery:
    def __init__(self, p: BatteryParams | Callable[[], BatteryParams] = BatteryParams()) -> None:
        """``p``: the parameters, or a callable returning the ones in force (the flight controller's configuration,
        so that a parameter set applies on the next step)."""
        self._params: Callable[[], BatteryParams] = p if callable(p) else (lambda: p)
        self.used_mah = 0.0
        self.current = self.p.idle_current
        self.simulated = 1.0  # the battery simulator's charge (0..1)
        self.wrong: float | None = None  # an injected ``battery wrong``: the charge reported instead of the model's

    @property
    def p(self) -> BatteryParams:
        return self._params()

    @p.setter
    def p(self, p: BatteryParams) -> None:
        self._params = lambda: p

    def update(self, thrust_ratio: float, dt: float) -> None:
        """``thrust_ratio``: commanded collective over hover thrust (0 when disarmed)."""
        p = self.p
        self.current = p.idle_current + p.hover_current * max(0.0, thrust_ratio) ** 1.5
        self.used_mah += self.current * dt / 3.6

    def simulate(self, armed: bool, dt: float) -> None:
        """One step of PX4's battery simulator: drain ``dt`` s worth while armed, full when disarmed, then the
        floor (applied to the stored charge, so lowering SIM_BAT_MIN_PCT later drains on from the floor)."""
        p = self.p
        self.simulated = self.simulated - dt / p.sim_drain if armed else 1.0
        self.simulated = max(self.simulated, p.sim_min_pct / 100.0)

    @property
    def remaining(self) -> float:
        if self.wrong is not None:
            return self.wrong
        if self.p.sim_enable:
            return self.simulated
        return max(0.0, 1.0 - self.used_mah / self.p.capacity_mah)

    @property
    def voltage(self) -> float:
        p = self.p
        return p.cells * (3.5 + 0.7 * self.remaining) - p.resistance * self.current

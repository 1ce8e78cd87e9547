"""Process plumbing shared by the simulator and autopilot processes: stop signals and loop statistics."""

from __future__ import annotations

import signal
import threading
from dataclasses import dataclass, field

import numpy as np


class StopFlag:
    """Set by SIGINT/SIGTERM (or by code); loops poll it and shut down cleanly."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signum: int | None = None

    def install(self) -> StopFlag:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, _frame: object) -> None:
        self.signum = signum
        self.event.set()

    def set(self) -> None:
        self.event.set()

    def __bool__(self) -> bool:
        return self.event.is_set()

    @property
    def exit_code(self) -> int | None:
        """128 + signal number after a signal, as shells report it."""
        return 128 + self.signum if self.signum is not None else None


def percentiles_ms(samples: list[float]) -> dict[str, float] | None:
    if not samples:
        return None
    a = np.asarray(samples) * 1e3
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max()),
            "n": int(a.size)}  # fmt: skip


@dataclass
class LoopStats:
    """Wall-clock statistics of a periodic loop (real-time mode)."""

    period: float
    periods: list[float] = field(default_factory=list)
    latencies: list[float] = field(default_factory=list)
    deadline_misses: int = 0
    stale_inputs: int = 0

    def summary(self) -> dict[str, object]:
        errors = [abs(p - self.period) for p in self.periods]
        return {
            "target_period_ms": self.period * 1e3,
            "period_ms": percentiles_ms(self.periods),
            "period_error_ms": percentiles_ms(errors),
            "deadline_misses": self.deadline_misses,
            "stale_inputs": self.stale_inputs,
            "sensor_to_actuator_latency_ms": percentiles_ms(self.latencies),
        }

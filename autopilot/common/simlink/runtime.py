"""Process plumbing shared by the simulator and autopilot processes: stop signals and loop statistics."""

from __future__ import annotations

import signal
import threading
from collections import deque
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


WINDOW = 360_000


def percentiles_ms(samples) -> dict[str, float] | None:
    a = np.fromiter(samples, dtype=float) * 1e3
    if a.size == 0:
        return None
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max()),
            "n": int(a.size)}  # fmt: skip


@dataclass
class LoopStats:
    """Wall-clock statistics of a periodic loop (real-time mode)."""

    period: float
    # the newest samples only (an hour at 100 Hz), so long flights keep memory and summary cost bounded
    periods: deque[float] = field(default_factory=lambda: deque(maxlen=WINDOW))
    latencies: deque[float] = field(default_factory=lambda: deque(maxlen=WINDOW))
    deadline_misses: int = 0
    stale_inputs: int = 0

    def summary(self) -> dict[str, object]:
        errors = np.abs(np.fromiter(self.periods, dtype=float) - self.period)
        return {
            "target_period_ms": self.period * 1e3,
            "period_ms": percentiles_ms(self.periods),
            "period_error_ms": percentiles_ms(errors),
            "deadline_misses": self.deadline_misses,
            "stale_inputs": self.stale_inputs,
            "sensor_to_actuator_latency_ms": percentiles_ms(self.latencies),
        }

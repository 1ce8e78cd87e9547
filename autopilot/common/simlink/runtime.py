"""Process plumbing shared by the simulator and autopilot processes: stop signals and loop statistics."""

from __future__ import annotations

import gc
import math
import os
import signal
import threading
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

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


def freeze_startup_objects() -> None:
    """Move everything allocated at start-up (pymavlink's dialect, numpy, zenoh: some 50 000 objects) out of the
    garbage collector's reach before a loop starts. A full collection over them takes ~15 ms on the CI-class VM,
    longer than a control period; afterwards it sees only what the loop itself keeps (tests/bench/
    bench_fleet_capacity.py shows the period error it removes)."""
    gc.collect()
    gc.freeze()


RT_PRIORITY = 50  # PX4 posix's SCHED_PRIORITY_DEFAULT: the middle of SCHED_FIFO's 1-99
RT_PRIORITY_ENV = "SITL_RT_PRIORITY"  # "0": keep the normal scheduler (e.g. to compare, or on a shared machine)


LINK_THREADS = ("rx-", "tx-", "net-")  # Zenoh's threads that read, write and poll the link's sockets
LINK_PRIORITY = RT_PRIORITY - 1  # below the loops: a loop is never preempted by the delivery of its next sample


def realtime_priority() -> bool:
    """Run the calling thread (a real-time control loop) under SCHED_FIFO, as PX4's posix build starts its tasks
    (platforms/posix/src/px4/common/tasks.cpp), and like it fall back to the normal scheduler without the
    privilege (EPERM: not root and no CAP_SYS_NICE). Zenoh's link threads (:data:`LINK_THREADS`) go to
    SCHED_FIFO just below it: a sample's way from one loop to the other (the simulator's writer, the autopilot's
    reader) then waits for no process on the normal scheduler, which with ten vehicles on two cores (or any
    other load) made a sample arrive milliseconds late. Every one of these threads runs briefly and sleeps, so
    nothing is starved (and the kernel keeps 5 % of each second for the normal scheduler anyway). Never for
    lockstep loops, which run flat out. Returns whether the loop's own priority took effect."""
    if os.environ.get(RT_PRIORITY_ENV, "1").strip() == "0":
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(RT_PRIORITY))
    except (AttributeError, OSError):  # not Linux, or no privilege
        return False
    for tid in link_threads():
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(LINK_PRIORITY))
        except OSError:  # the thread ended meanwhile
            continue
    return True


def link_threads() -> list[int]:
    """Thread ids of this process's Zenoh link threads (Linux: /proc/self/task/*/comm)."""
    tids = []
    for task in Path("/proc/self/task").iterdir():
        try:
            name = (task / "comm").read_text().strip()
        except OSError:
            continue
        if name.startswith(LINK_THREADS):
            tids.append(int(task.name))
    return tids


WINDOW = 360_000  # samples a SampleWindow keeps: an hour at 100 Hz
RECENT = 3_000  # samples a live status summarises: the last 30 s at 100 Hz


class SampleWindow:
    """The newest ``size`` samples of a per-step quantity, in one float64 array allocated and written in full at
    the first sample: 2.9 MB for an hour at 100 Hz, the same after the first step as after a day (and nothing if
    the quantity is never sampled). Also counts every sample and keeps the largest, so the whole run's count and
    maximum survive the window."""

    def __init__(self, size: int = WINDOW) -> None:
        self.size = size
        self._a = np.zeros(0)
        self._next = 0
        self.count = 0  # samples appended in all
        self.max = -math.inf  # the largest of them

    def append(self, x: float) -> None:
        if not self._a.size:
            self._a = np.full(self.size, np.nan)  # every page written now, not one by one over the next hour
        self._a[self._next] = x
        self._next = (self._next + 1) % self.size
        self.count += 1
        if x > self.max:
            self.max = x

    def __len__(self) -> int:
        return min(self.count, self.size)

    def values(self, last: int | None = None) -> np.ndarray:
        """The samples in the window, oldest first (a copy); only the newest ``last`` of them if given."""
        n = len(self) if last is None else max(0, min(last, len(self)))
        if n <= self._next:
            return self._a[self._next - n : self._next].copy()
        return np.concatenate([self._a[self.size - (n - self._next) :], self._a[: self._next]])

    def __iter__(self) -> Iterator[float]:
        return iter(self.values().tolist())


def percentiles_ms(samples: SampleWindow | Iterable[float], last: int | None = None) -> dict[str, float] | None:
    """p50, p99 and max in ms, and n, of the samples (a window's: its newest ones, or its newest ``last``, and
    then ``n_total`` and ``max`` cover all it was given)."""
    a = (samples.values(last) if isinstance(samples, SampleWindow) else np.fromiter(samples, dtype=float)) * 1e3
    if a.size == 0:
        return None
    out = {
        "p50": float(np.percentile(a, 50)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
        "n": int(a.size),
    }
    if isinstance(samples, SampleWindow) and samples.count > a.size:
        out["n_total"] = samples.count
        out["max"] = samples.max * 1e3
    return out


@dataclass
class LoopStats:
    """Wall-clock statistics of a periodic loop (real-time mode)."""

    period: float
    # the newest samples only (an hour at 100 Hz), so long flights keep memory and summary cost bounded
    periods: SampleWindow = field(default_factory=SampleWindow)
    latencies: SampleWindow = field(default_factory=SampleWindow)
    deadline_misses: int = 0
    stale_inputs: int = 0

    def summary(self, last: int | None = None) -> dict[str, object]:
        """Percentiles over the window, or over its newest ``last`` samples: a live status wants the recent
        figures, and sorting an hour's window every second would itself make the loop late."""
        errors = np.abs(self.periods.values(last) - self.period)
        return {
            "target_period_ms": self.period * 1e3,
            "period_ms": percentiles_ms(self.periods, last),
            "period_error_ms": percentiles_ms(errors),
            "deadline_misses": self.deadline_misses,
            "stale_inputs": self.stale_inputs,
            # of every loop period so far: the share that found no fresh sensor sample (acted on nothing new)
            "stale_share": self.stale_inputs / max(1, self.periods.count + 1),
            "sensor_to_actuator_latency_ms": percentiles_ms(self.latencies, last),
        }

"""What both ends of the simulator link do alike: watch the other process's liveliness, and report status and events.

Each process declares a liveliness token (keys.ALIVE_SIM or keys.ALIVE_AUTOPILOT) and watches the other's. Zenoh
calls back on its own thread; :class:`PeerWatch` only queues there, and the main loop reads the transitions, so the
control loop never races a callback. :class:`StatusReporter` publishes the process's status as JSON on its status
key, about once a second and at once on every event, and keeps the events for the run's report.
"""

from __future__ import annotations

import json
import logging
import queue
import time
from collections.abc import Callable, Iterator
from typing import Any

import zenoh


class PeerWatch:
    """The liveliness of the process on the other end of the link (one key)."""

    def __init__(self, key: str) -> None:
        self.key = key
        self.alive = False
        self.seen = False  # it was up at least once
        self._changes: queue.SimpleQueue[tuple[str, bool, float]] = queue.SimpleQueue()

    def declare(self, session: zenoh.Session, key_expr: str) -> None:
        """Watch ``key_expr`` (which covers ``key``), with the tokens already present."""
        session.liveliness().declare_subscriber(key_expr, self._on_sample, history=True)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        # Zenoh's callback thread: hand the event over and nothing else.
        self._changes.put((str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT, time.monotonic()))

    def changes(self) -> Iterator[tuple[bool, float]]:
        """The transitions since the last call: (now alive, monotonic time the token event arrived)."""
        while True:
            try:
                key, alive, at = self._changes.get_nowait()
            except queue.Empty:
                return
            if key != self.key or alive == self.alive:
                continue
            self.alive = alive
            self.seen = self.seen or alive
            yield alive, at


class StatusReporter:
    """Periodic and event-driven status on a Zenoh key; the events are kept for the report."""

    def __init__(
        self,
        status: Callable[[], dict[str, Any]],
        log: logging.Logger,
        period: float = 1.0,
        context: Callable[[], dict[str, Any]] | None = None,
    ) -> None:
        self._status = status
        self._log = log
        self.period = period  # s, wall
        self._context = context  # extra fields stamped on every event (e.g. the simulated time)
        self.events: list[dict[str, Any]] = []
        self._pub: zenoh.Publisher | None = None
        self._last = 0.0

    def attach(self, publisher: zenoh.Publisher) -> None:
        self._pub = publisher

    def event(self, what: str, level: int = logging.WARNING, **details: Any) -> dict[str, Any]:
        context = self._context() if self._context else {}
        e = {"wall": time.time(), **context, "event": what, **details}
        self.events.append(e)
        self._log.log(level, "%s %s", what, {**context, **details} if context or details else "")
        self.publish(force=True)
        return e

    def recent(self, n: int = 10) -> list[dict[str, Any]]:
        return self.events[-n:]

    def publish(self, force: bool = False) -> None:
        now = time.monotonic()
        if self._pub is None or (not force and now - self._last < self.period):
            return
        self._last = now
        self._pub.put(json.dumps(self._status()).encode())

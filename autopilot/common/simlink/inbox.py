"""Where a node's main loop waits for simulator-link frames: a Zenoh FIFO subscriber, and a waker for the wait.

Why not a callback: a Python callback makes Zenoh's receive thread take the GIL for every frame and hand it over
through a queue, so each frame costs two thread wake-ups and a GIL hand-off, and waits whenever the main thread
is busy. A FIFO channel is filled in Rust without the GIL, and the main thread, blocked in ``recv()`` with the GIL
released, wakes once. In lockstep that is a quarter of a step on the 2-core VM (docs/architecture.md §5).

``recv()`` has no timeout. A :class:`Waker` thread interrupts it with an empty, session-local sample on the
inbox's key (``Locality.SESSION_LOCAL``: no other process sees it): every ``period``, so deadlines, the stop flag
and liveliness changes are noticed, and at once when a watched socket (the autopilot's MAVLink links) has data.
"""

from __future__ import annotations

import logging
import select
import threading
from collections.abc import Callable, Sequence

import zenoh

log = logging.getLogger(__name__)

CAPACITY = 4096  # frames; a full channel holds Zenoh's receive thread back (lockstep's BLOCK, end to end)
WAKE = b""  # what get() returns when woken: no simulator-link frame is empty


class Inbox:
    """One FIFO subscriber the main loop blocks on; :meth:`wake` interrupts the wait from any thread."""

    def __init__(self, session: zenoh.Session, key_expr: str, wake_key: str | None = None) -> None:
        self._sub = session.declare_subscriber(key_expr, zenoh.handlers.FifoChannel(CAPACITY))
        self._wake = session.declare_publisher(wake_key or key_expr, allowed_destination=zenoh.Locality.SESSION_LOCAL)

    def get(self) -> bytes:
        """The next frame, waiting for it; :data:`WAKE` when woken instead."""
        return self._sub.recv().payload.to_bytes()

    def get_newest(self) -> zenoh.Sample | None:
        """Waits for the next sample, then takes what is queued behind it: the newest sample (with its
        timestamp), or None if only woken."""
        s = self._sub.recv()
        newest = s if len(s.payload) else None
        while (more := self._sub.try_recv()) is not None:
            if len(more.payload):
                newest = more
        return newest

    def try_get(self) -> bytes | None:
        s = self._sub.try_recv()
        return None if s is None else s.payload.to_bytes()

    def wake(self) -> None:
        self._wake.put(WAKE)


class Waker:
    """A thread that wakes inboxes every ``period`` s, and as soon as one of ``fds()`` is readable.

    With sockets, it waits for :meth:`served` (the main loop has read them) before watching them again, so
    unread data wakes the loop once, not in a spin.
    """

    def __init__(self, inboxes: Sequence[Inbox], period: float, fds: Callable[[], list[int]] | None = None) -> None:
        self._inboxes = inboxes
        self.period = period
        self._fds = fds
        self._served = threading.Event()
        self._served.set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="inbox-waker", daemon=True)

    def __enter__(self) -> Waker:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._served.set()
        self._thread.join()

    def served(self) -> None:
        self._served.set()

    def _run(self) -> None:
        # Nothing may end this thread but __exit__: without it a loop blocked in recv() would never see its stop
        # flag or a dead peer again.
        while not self._stop.is_set():
            try:
                self._wait()
                if self._stop.is_set():
                    return
                for inbox in self._inboxes:
                    inbox.wake()
            except Exception:  # logged, and the next period tries again
                log.exception("inbox waker")
                self._stop.wait(self.period)

    def _wait(self) -> None:
        if self._fds is None:
            self._stop.wait(self.period)
            return
        self._served.wait(self.period)
        self._served.clear()
        fds = self._fds()
        if not fds:
            self._stop.wait(self.period)
            return
        try:
            select.select(fds, [], [], self.period)
        except (OSError, ValueError):  # a link closed under us (a tcpin client left): look again
            self._stop.wait(self.period)

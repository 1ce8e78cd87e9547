"""Zenoh sessions for the simulator link: loopback peer mode by default, a config file for anything else.

Defaults (docs/architecture.md §6, docs/conventions.md, Simulator link): peer mode, explicit TCP endpoints on
127.0.0.1, multicast scouting off, and a 1 s link lease (keep-alive 4) so a hung peer is noticed in about a second
rather than ten. The simulator listens on ``tcp/127.0.0.1:<7446 + vehicle id>`` and the autopilot connects there;
``--listen``/``--connect`` or ``--zenoh-config FILE`` (JSON5, Zenoh's own format) put the link anywhere, e.g.
through a router for a fleet spread over machines.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

log = logging.getLogger(__name__)

BASE_PORT = 7446
LEASE_MS = 1000
# s wall: through a router, how long the other process's liveliness token may stay away, once this process's own
# link to the router is up again, before the other process counts as lost (a router restart takes about a second;
# docs/fleet.md, "Link faults")
LINK_GRACE = 5.0
LINK_TIMEOUT = 60.0  # s wall: the longest a lockstep run waits for a lost router link to come back
ROUTER_WAIT = 30.0  # s wall: how long a client tries to reach its router at start-up


def default_endpoint(vehicle_id: int) -> str:
    return f"tcp/127.0.0.1:{BASE_PORT + vehicle_id}"


@dataclass(frozen=True)
class ZenohSettings:
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: Path | None = None
    multicast: bool = False
    lease_ms: int = LEASE_MS
    extra: tuple[tuple[str, str], ...] = field(default_factory=tuple)  # (key, JSON5 value) pairs

    def config(self) -> zenoh.Config:
        cfg = zenoh.Config.from_file(str(self.config_file)) if self.config_file else zenoh.Config()
        if not self.config_file:
            cfg.insert_json5("mode", '"peer"')
            cfg.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast))
            cfg.insert_json5("transport/link/tx/lease", str(self.lease_ms))
            cfg.insert_json5("transport/link/tx/keep_alive", "4")
            # A frozen peer's kernel still accepts TCP connections; the handshake then waits for an answer that
            # never comes, and session.close() waits for that handshake. Bound it to the lease.
            cfg.insert_json5("transport/unicast/open_timeout", str(self.lease_ms))
            cfg.insert_json5("transport/unicast/accept_timeout", str(self.lease_ms))
        if self.listen or not self.config_file:
            # Zenoh's peer default listens on every interface (tcp/[::]:0): a side that only connects listens nowhere
            cfg.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        if self.connect:
            cfg.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        for k, v in self.extra:
            cfg.insert_json5(k, v)
        return cfg

    @property
    def routed(self) -> bool:
        """A client of a router: the other process is reached only through it, so a lost liveliness token may be
        the router's fault rather than the other process's."""
        return bool(json.loads(self.config().get_json("mode")) == "client")

    def open(self, stop: Callable[[], bool] = lambda: False) -> zenoh.Session:
        """The session. A client whose router is not up yet (a router restarting while this process starts)
        tries again every half second for ROUTER_WAIT, or until ``stop()``; Zenoh's client gives up at once."""
        log.debug("opening zenoh session: listen=%s connect=%s file=%s", self.listen, self.connect, self.config_file)
        deadline = time.monotonic() + ROUTER_WAIT
        while True:
            try:
                return zenoh.open(self.config())
            except zenoh.ZError as exc:
                if not self.routed or time.monotonic() > deadline or stop():
                    raise
                log.warning("no router yet (%s); trying again", str(exc).split(" at ")[0])
                time.sleep(0.5)


def router_link_up(session: zenoh.Session) -> bool:
    """Whether a client session is connected to its router now."""
    return bool(session.info.routers_zid())


class LinkWatch:
    """Through a router: whether the other process, whose token is gone, has been gone for good. Its absence counts
    only while this process's own link to the router is up (a router restart takes both tokens away at once), and
    from when that link came back; it is lost after :data:`LINK_GRACE` of that, or :data:`LINK_TIMEOUT` in all."""

    def __init__(self, session: zenoh.Session, grace: float = LINK_GRACE, timeout: float = LINK_TIMEOUT) -> None:
        self._session = session
        self.grace, self.timeout = grace, timeout
        self.gone_since: float | None = None
        self._counted_from = 0.0
        self.router_down = False

    def gone(self, now: float) -> bool:
        """The other process's token is absent at ``now``; True once that counts as lost."""
        if self.gone_since is None:
            self.gone_since = self._counted_from = now
        self.router_down = not router_link_up(self._session)
        if self.router_down:
            self._counted_from = now
        return now - self._counted_from > self.grace or now - self.gone_since > self.timeout

    def back(self, now: float) -> float | None:
        """The token is present again: how long it was away (None if it was not)."""
        if self.gone_since is None:
            return None
        away, self.gone_since, self.router_down = now - self.gone_since, None, False
        return away


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("Zenoh link")
    g.add_argument("--listen", action="append", default=[], metavar="ENDPOINT", help="Zenoh endpoint to listen on")
    g.add_argument("--connect", action="append", default=[], metavar="ENDPOINT", help="Zenoh endpoint to connect to")
    g.add_argument("--zenoh-config", type=Path, metavar="FILE", help="Zenoh JSON5 configuration file")
    g.add_argument("--multicast", action="store_true", help="enable Zenoh multicast scouting (off by default)")


def settings_from_args(
    args: argparse.Namespace, *, default_listen: tuple[str, ...] = (), default_connect: tuple[str, ...] = ()
) -> ZenohSettings:
    explicit = bool(args.listen or args.connect or args.zenoh_config)
    return ZenohSettings(
        listen=tuple(args.listen) if explicit else default_listen,
        connect=tuple(args.connect) if explicit else default_connect,
        config_file=args.zenoh_config,
        multicast=args.multicast,
    )


def publisher(session: zenoh.Session, key: str, lockstep: bool = True, trigger: bool = False) -> zenoh.Publisher:
    """Sensor and actuator publishers: reliable, REAL_TIME priority; BLOCK so nothing is silently dropped in
    lockstep, DROP in real time where the newest sample is what matters.

    Only the message that completes a step (``trigger``: HIL_SENSOR one way, the motors the other) is express.
    An express put flushes at once, which costs about 24 µs of the caller's time against 1 µs for a batched one;
    the batched messages of the step go out with it, in order, since all share one priority queue.
    """
    return session.declare_publisher(
        key,
        congestion_control=zenoh.CongestionControl.BLOCK if lockstep else zenoh.CongestionControl.DROP,
        priority=zenoh.Priority.REAL_TIME,
        express=trigger,
        reliability=zenoh.Reliability.RELIABLE,
    )

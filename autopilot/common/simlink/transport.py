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
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

log = logging.getLogger(__name__)

BASE_PORT = 7446
LEASE_MS = 1000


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

    def open(self) -> zenoh.Session:
        log.debug("opening zenoh session: listen=%s connect=%s file=%s", self.listen, self.connect, self.config_file)
        return zenoh.open(self.config())


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("Zenoh link")
    g.add_argument("--listen", action="append", default=[], metavar="ENDPOINT", help="Zenoh endpoint to listen on")
    g.add_argument("--connect", action="append", default=[], metavar="ENDPOINT", help="Zenoh endpoint to connect to")
    g.add_argument("--zenoh-config", type=Path, metavar="FILE", help="Zenoh JSON5 configuration file")
    g.add_argument("--multicast", action="store_true", help="enable Zenoh multicast scouting (off by default)")


def settings_from_args(args: argparse.Namespace, *, default_listen: tuple[str, ...] = (),
                       default_connect: tuple[str, ...] = ()) -> ZenohSettings:  # fmt: skip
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

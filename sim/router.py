"""``python -m sim.router``: a Zenoh router for simulators and autopilots on different machines (no broker of our own).

    python -m sim.router --listen tcp/0.0.0.0:7447              # on the simulators' host
    python -m sim.router --zenoh-config examples/zenoh/router.json5
    python -m sim.router --zenoh-config secure/router.json5 --log-denials    # TLS + access control (sim.secure_link)

It is Zenoh's own router, run by the eclipse-zenoh package (a session opened in ``router`` mode); ``zenohd`` does the
same job. Simulators and autopilots reach it as Zenoh clients (``--zenoh-config examples/zenoh/sim-client.json5``,
see docs/fleet.md). Without a file: listen on ``--listen`` (default tcp/127.0.0.1:7447), multicast scouting off,
a 1 s lease.
Zenoh's own log goes to stderr (``RUST_LOG`` if set, else warnings); ``--log-denials`` adds its access-control
trace, where every key a client was refused is named with the client's certificate common name or user name (the
lines with ``is unauthorized to Put (ingress)``) and every message dropped is a ``Msg intercepted!`` line.
The router runs until SIGINT or SIGTERM, then closes its session. Exit status: 0 stopped by a signal, 2 bad
arguments or a listen endpoint that cannot be opened.

:func:`open_router` opens the same router in the calling process (tests, benchmarks).
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
from pathlib import Path

import zenoh

from autopilot.common.exitcodes import ExitCode
from autopilot.common.simlink.transport import LEASE_MS

DEFAULT_LISTEN = "tcp/127.0.0.1:7447"
ZENOH_LOG = "warn"
DENIALS_LOG = "zenoh::net::routing::interceptor=trace"  # the access-control decisions and the dropped messages

log = logging.getLogger("sim.router")


def router_config(listen: tuple[str, ...] = (), config_file: Path | None = None) -> zenoh.Config:
    """Router mode; ``listen`` replaces the file's endpoints. Without a file: scouting off, loopback by default."""
    if config_file is not None:
        cfg = zenoh.Config.from_file(str(config_file))
    else:
        cfg = zenoh.Config()
        cfg.insert_json5("scouting/multicast/enabled", "false")
        cfg.insert_json5("scouting/gossip/enabled", "false")
        # the lease the router announces is how soon its clients notice it gone (or cut off): a second, as they
        # notice each other (docs/architecture.md §6), not Zenoh's default 10 s
        cfg.insert_json5("transport/link/tx/lease", str(LEASE_MS))
        cfg.insert_json5("transport/link/tx/keep_alive", "4")
        listen = listen or (DEFAULT_LISTEN,)
    cfg.insert_json5("mode", '"router"')
    if listen:
        cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    return cfg


def listen_endpoints(cfg: zenoh.Config) -> list[str]:
    """The endpoints a router with this configuration listens on."""
    endpoints = json.loads(cfg.get_json("listen/endpoints"))
    return list(endpoints.get("router", []) if isinstance(endpoints, dict) else endpoints)


def open_router(listen: tuple[str, ...] = (), config_file: Path | None = None) -> zenoh.Session:
    """A Zenoh router in this process; close the session to stop it."""
    return zenoh.open(router_config(listen, config_file))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sim.router", description=__doc__.split("\n\n")[2].replace("\n", " "))
    p.add_argument(
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help=f"endpoint to listen on, repeatable (default {DEFAULT_LISTEN}, or the file's)",
    )
    p.add_argument(
        "--zenoh-config", type=Path, metavar="FILE", help="Zenoh JSON5 configuration (mode is set to router)"
    )
    p.add_argument(
        "--log-denials",
        action="store_true",
        help=f"log access-control decisions and dropped messages (adds {DENIALS_LOG} to Zenoh's log)",
    )
    p.add_argument("--json", action="store_true", help="print the router's id and endpoints as JSON once it is up")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv for debug)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(asctime)s router[%(process)d] %(levelname)s: %(message)s",
    )
    zenoh.init_log_from_env_or(ZENOH_LOG + ("," + DENIALS_LOG if args.log_denials else ""))
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        cfg = router_config(tuple(args.listen), args.zenoh_config)
        session = zenoh.open(cfg)
    except (zenoh.ZError, ValueError, OSError) as exc:
        print(f"error: the router did not start: {exc}", file=sys.stderr)
        return ExitCode.USAGE
    info = {"zid": str(session.info.zid()), "listen": listen_endpoints(cfg)}
    print(json.dumps(info) if args.json else f"Zenoh router {info['zid']} on {', '.join(info['listen'])}", flush=True)
    try:
        while not stop.wait(0.5):
            pass
    finally:
        session.close()
    return ExitCode.OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

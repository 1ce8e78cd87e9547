"""``python -m gcs``: a ground-station command line that speaks only MAVLink.

It works against any PX4-compatible vehicle. Today it has one command, ``heartbeat``; missions, monitoring,
attitude commands, parameters, recording and plots come with the MAVLink vehicle interface.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from rich.console import Console
from rich.table import Table

os.environ.setdefault("MAVLINK20", "1")

DEFAULT_URL = "udpin:127.0.0.1:14550"
EXIT_OK, EXIT_NO_VEHICLE, EXIT_USAGE = 0, 1, 2


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m gcs", description=__doc__.split("\n\n")[0] + " "
                                "Exit status: 0 success, 1 no vehicle answered, 2 bad arguments.")  # fmt: skip
    p.add_argument("--url", default=DEFAULT_URL, help=f"pymavlink connection string (default {DEFAULT_URL})")
    p.add_argument("--sysid", type=int, help="talk to this vehicle only (default: the first autopilot heard)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    sub = p.add_subparsers(dest="command", required=True)
    hb = sub.add_parser("heartbeat", help="wait for a vehicle's HEARTBEAT and show who it is")
    hb.add_argument("--timeout", type=float, default=10.0, help="seconds to wait (default 10)")
    return p


def _describe(msg, mavlink) -> dict:
    def enum_name(enum: str, value: int) -> str:
        entry = mavlink.enums.get(enum, {}).get(value)
        return entry.name if entry is not None else str(value)

    return {
        "sysid": msg.get_srcSystem(),
        "compid": msg.get_srcComponent(),
        "autopilot": enum_name("MAV_AUTOPILOT", msg.autopilot),
        "type": enum_name("MAV_TYPE", msg.type),
        "armed": bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
        "base_mode": msg.base_mode,
        "custom_mode": msg.custom_mode,
        "system_status": enum_name("MAV_STATE", msg.system_status),
    }


def cmd_heartbeat(args: argparse.Namespace, console: Console) -> int:
    from pymavlink import mavutil

    try:
        conn = mavutil.mavlink_connection(args.url, source_system=255, source_component=190)
    except Exception as exc:  # pymavlink raises plain exceptions for bad connection strings
        console.print(f"[red]error:[/] cannot open {args.url!r}: {exc}")
        return EXIT_USAGE
    mavlink = mavutil.mavlink
    deadline = time.monotonic() + args.timeout
    try:
        with console.status(f"waiting for a heartbeat on {args.url} …", spinner="dots"):
            while time.monotonic() < deadline:
                msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
                if msg is None or msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                    continue  # ground stations and other non-vehicles
                if args.sysid is not None and msg.get_srcSystem() != args.sysid:
                    continue
                info = _describe(msg, mavlink)
                if args.json:
                    print(json.dumps(info))
                else:
                    t = Table(title="vehicle", show_header=False)
                    for k, v in info.items():
                        t.add_row(k, str(v))
                    console.print(t)
                return EXIT_OK
    finally:
        conn.close()
    who = f"vehicle {args.sysid}" if args.sysid is not None else "any vehicle"
    console.print(f"[red]error:[/] no heartbeat from {who} on {args.url} within {args.timeout:g} s. "
                  "Is the vehicle running and sending to this address? (PX4-style vehicles send ground-station "
                  "traffic to UDP 14550 and API traffic to 14540 + id − 1.)")  # fmt: skip
    return EXIT_NO_VEHICLE


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    console = Console(stderr=args.json)
    if args.command == "heartbeat":
        return cmd_heartbeat(args, console)
    return EXIT_USAGE  # pragma: no cover


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

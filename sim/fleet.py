"""``python -m sim sitl``: a PX4-style SITL fleet that waits for ground software, in one command.

    python -m sim sitl                          # one vehicle on PX4 SITL's ports; connect QGC, MAVSDK, ...
    python -m sim sitl --vehicles 3 --speed 2   # three vehicles, lockstep at 2x real time
    python -m sim sitl --free-ports --json      # ports chosen by the kernel, printed as JSON (scripts, CI)

Each vehicle is a simulator and an autopilot process (sim.stack.SitlStack). Unlike ``python -m sim
--spawn-autopilot`` the vehicles neither arm nor fly by themselves: they wait on the ground, armable, for a ground
station or an API client, as PX4 SITL does. The command waits until every vehicle is armable with a home position,
prints where to connect (pymavlink, MAVProxy, QGC, MAVSDK), shows each vehicle's live status, and runs until
SIGINT or SIGTERM (Ctrl-C), then stops and reaps every process.

Ports are PX4 SITL's unless told otherwise: every vehicle's ground-station link to UDP 14550 (QGC tells the
vehicles apart by sysid = vehicle id), vehicle N's API link to UDP 14540 + N - 1 (MAVSDK), its simulator link on
tcp/127.0.0.1:<7446 + N>. The fleet itself watches its vehicles on a link of its own (one more free UDP port), so it
never takes 14550 or 14540 from QGC or MAVSDK, which may start before or after it.

Exit status: 0 stopped by SIGINT/SIGTERM, every process reaped; 1 a simulator or autopilot exited by itself (the
others are stopped); 2 bad arguments; 3 the fleet did not start or become healthy in time (a port in use, a bad
scenario; the failing process's output is printed); 4 stopped, but a process had to be killed.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import select
import signal
import sys
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rich.console import Console, Group
from rich.live import Live
from rich.table import Table
from rich.text import Text

from autopilot.common import vehicle_status
from autopilot.common.exitcodes import ExitCode
from autopilot.common.mavlink_dialect import mavutil
from autopilot.common.scenario_file import CONTROLLERS, DEFAULT_PROFILE, FEEDBACK, PROFILES
from autopilot.common.simlink import transport
from sim.cli import add_wind_arguments
from sim.stack import SitlStack, StackError, VehicleEndpoints

m = mavutil.mavlink


PX4_GCS_PORT = 14550  # every vehicle's ground-station link
PX4_API_PORT = 14540  # vehicle N's API link: 14540 + N - 1
PX4_PAYLOAD_PORT = 14280  # vehicle N listens for payload components on 14280 + N - 1
ZENOH_PORT = transport.BASE_PORT + 1  # vehicle N's simulator link: 7446 + N
STALE_S = 3.0
SPEED_WINDOW_S = 5.0

log = logging.getLogger("sim.fleet")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m sim sitl",
        description=" ".join(__doc__.split("\n\n")[2:5]).replace("\n", " ").replace("``", ""),
    )
    p.add_argument("--vehicles", type=int, default=1, metavar="N", help="number of vehicles, ids 1-N (default 1)")
    p.add_argument(
        "--first-id",
        type=int,
        default=1,
        metavar="ID",
        help="ids ID to ID + N - 1 instead (unique ids, keys and ports across hosts)",
    )
    p.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="lockstep pace as a multiple of real time (default 1; keep it at 5 or below for clients "
        "with wall-clock timeouts)",
    )
    p.add_argument("--realtime", action="store_true", help="simulate on the wall clock instead of lockstep")
    p.add_argument("--scenario", default="paper", help="built-in scenario ('paper') or a TOML file (default paper)")
    p.add_argument("--controller", choices=CONTROLLERS, help="attitude controller (default: the scenario's)")
    p.add_argument("--feedback", choices=FEEDBACK, help="state feedback (default: the scenario's)")
    p.add_argument(
        "--profile",
        choices=PROFILES,
        default=DEFAULT_PROFILE,
        help="px4: PX4 SITL's envelope and defaults; paper: as the paper flies (default %(default)s)",
    )
    ports = p.add_argument_group("ports (default PX4 SITL's)")
    ports.add_argument(
        "--gcs-port",
        type=int,
        metavar="PORT",
        help=f"UDP port every vehicle sends ground-station traffic to (default {PX4_GCS_PORT})",
    )
    ports.add_argument(
        "--api-port",
        type=int,
        metavar="PORT",
        help=f"UDP API port of vehicle 1, vehicle N on PORT + N - 1 (default {PX4_API_PORT})",
    )
    ports.add_argument(
        "--payload-port",
        type=int,
        metavar="PORT",
        help=f"UDP port vehicle 1 listens on for payload components (a smart battery), vehicle N on PORT + N - 1 "
        f"(default {PX4_PAYLOAD_PORT}; none with --free-ports)",
    )
    ports.add_argument(
        "--zenoh-port",
        type=int,
        metavar="PORT",
        help=f"TCP port of vehicle 1's simulator link, vehicle N on PORT + N - 1 (default {ZENOH_PORT})",
    )
    ports.add_argument(
        "--free-ports",
        action="store_true",
        help="let the kernel choose the ports not given (one ground-station port shared by all)",
    )
    z = p.add_argument_group("Zenoh router")
    z.add_argument(
        "--router",
        metavar="ENDPOINT",
        help="connect every simulator and autopilot only to this Zenoh router, as clients",
    )
    z.add_argument(
        "--zenoh-config",
        type=Path,
        metavar="FILE",
        help="the clients' Zenoh JSON5 with --router (default: client mode, scouting off, 1 s lease); {role} "
        "(sim, autopilot) and {id} in the name give each process its own, e.g. 'secure/{role}-{id}.json5'",
    )
    p.add_argument(
        "--autopilot-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="extra argument for every autopilot, e.g. --autopilot-arg=--params=p.json (repeatable)",
    )
    p.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="the simulators write their reports here when stopped (vehicle-N/ when several)",
    )
    p.add_argument(
        "--log-dir",
        type=Path,
        metavar="DIR",
        help="keep the processes' output here (default: a temporary directory, removed at the end)",
    )
    p.add_argument(
        "--healthy-timeout",
        type=float,
        metavar="S",
        help="seconds to wait for the vehicles to become armable (default 30 + 10 per vehicle)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the vehicles' endpoints as one JSON line on stdout once healthy (no live view)",
    )
    p.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv for debug)")
    add_wind_arguments(p)
    return p


def stack_from_args(args: argparse.Namespace) -> SitlStack:
    """The stack the options describe (ValueError for options that cannot work)."""
    if not 1 <= args.vehicles <= 244 or not 1 <= args.first_id <= 245 - args.vehicles:
        raise ValueError("--vehicles must be 1-244, and so must the ids from --first-id on (vehicle id = sysid)")
    if not args.speed > 0:
        raise ValueError("--speed must be positive")
    if args.zenoh_config and not args.router:
        raise ValueError("--zenoh-config goes with --router")

    def port(given: int | None, default: int) -> int | None:
        return given if given is not None else None if args.free_ports else default

    stack = SitlStack(
        vehicles_count=args.vehicles,
        speed=args.speed,
        realtime=args.realtime,
        scenario=args.scenario,
        duration=None,
        controller=args.controller,
        feedback=args.feedback,
        profile=args.profile,
        out=args.out,
        log_dir=args.log_dir,
        healthy_timeout=args.healthy_timeout or 30.0 + 10.0 * args.vehicles,
        shared_gcs_port=True,
        autopilot_args=tuple(args.autopilot_arg),
        gcs_port=port(args.gcs_port, PX4_GCS_PORT),
        api_port=port(args.api_port, PX4_API_PORT),
        payload_port=port(args.payload_port, PX4_PAYLOAD_PORT),
        zenoh_port=None if args.router else port(args.zenoh_port, ZENOH_PORT),
        zenoh_router=args.router,
        zenoh_config=args.zenoh_config,
        monitor=True,
        first_id=args.first_id,
        wind=args.wind,
        turbulence=args.turbulence,
    )
    stack.check()
    return stack


# --- where to connect -------------------------------------------------------------------------------------------


def connections(ep: VehicleEndpoints, fleet: bool) -> dict[str, Any]:
    """How each client reaches vehicle ``ep`` (``fleet``: several vehicles share the ground-station port)."""
    target = f" --target-system {ep.vehicle_id}" if fleet else ""
    qgc = f"UDP {ep.gcs_port}" + (" (QGC's default link)" if ep.gcs_port == PX4_GCS_PORT else " (add a UDP Comm Link)")
    return {
        "id": ep.vehicle_id,
        "sysid": ep.vehicle_id,
        "gcs_port": ep.gcs_port,
        "api_port": ep.api_port,
        "zenoh": ep.zenoh_endpoint,
        "pymavlink": ep.gcs_url,
        "pymavlink_api": ep.api_url,
        "mavproxy": f"mavproxy.py --master={ep.gcs_url}{target}",
        "qgc": qgc,
        "mavsdk": ep.mavsdk_url,
        "gcs_cli": f"python -m gcs --url {ep.gcs_url}" + (f" --sysid {ep.vehicle_id}" if fleet else ""),
    }


def endpoints(stack: SitlStack) -> dict[str, Any]:
    """What ``--json`` prints once the fleet is healthy."""
    fleet = len(stack.vehicles) > 1
    return {
        "vehicles": [connections(ep, fleet) for ep in stack.vehicles],
        "mode": "realtime" if stack.realtime else "lockstep",
        "speed": stack.speed,
        "scenario": stack.scenario,
        "profile": stack.profile,
        "router": stack.zenoh_router,
        "monitor": stack.monitor_url,
        "log_dir": str(stack.log_dir),
        "pids": {name: p.pid for name, p in stack.processes.items()},
        "pid": os.getpid(),
    }


def endpoints_view(stack: SitlStack) -> Group:
    """Where to connect: the ground-station port all vehicles share, then a row per vehicle."""
    fleet = len(stack.vehicles) > 1
    pace = "real time" if stack.realtime else f"lockstep at {stack.speed:g}× real time"
    first = connections(stack.vehicles[0], fleet)
    head = Table.grid(padding=(0, 2))
    head.add_column(style="bold", no_wrap=True)
    head.add_column()
    head.add_row("QGroundControl", first["qgc"] + (", every vehicle on it" if fleet else ""))
    head.add_row("MAVProxy", first["mavproxy"].replace(f"--target-system {first['sysid']}", "--target-system N"))
    head.add_row("pymavlink", first["pymavlink"] + ("  (tell the vehicles apart by sysid)" if fleet else ""))
    head.add_row("gcs CLI", first["gcs_cli"].replace(f"--sysid {first['sysid']}", "--sysid N"))
    t = Table(title="per vehicle", title_justify="left")
    t.add_column("sysid", justify="right", style="bold")
    t.add_column("MAVSDK (API link)")
    t.add_column("pymavlink (API link)")
    t.add_column("simulator link" + (" (router)" if stack.zenoh_router else ""))
    for ep in stack.vehicles:
        c = connections(ep, fleet)
        t.add_row(str(ep.vehicle_id), c["mavsdk"], c["pymavlink_api"], c["zenoh"])
    title = Text(
        f"SITL: {len(stack.vehicles)} vehicle{'s' if fleet else ''}, {pace}, waiting for a ground station", style="bold"
    )
    foot = Text(f"processes' output: {stack.log_dir}", style="dim")
    return Group(title, Text(f"ground station link: UDP {first['gcs_port']}", style="bold"), head, t, foot)


# --- live status ------------------------------------------------------------------------------------------------


@dataclass
class VehicleStatus:
    """What the fleet's own link has heard from one vehicle."""

    sysid: int
    heartbeat: float | None = None  # monotonic time of the last autopilot heartbeat
    mode: str | None = None
    armed: bool | None = None
    ready: bool | None = None  # SYS_STATUS pre-arm check
    rel_alt: float | None = None
    north_east: tuple[float, float] | None = None
    mission: tuple[int, int, int] | None = None  # seq, total, state
    vehicle_time: float | None = None  # s, from GLOBAL_POSITION_INT.time_boot_ms
    clock: deque[tuple[float, float]] = field(default_factory=deque)  # (wall, vehicle time) over SPEED_WINDOW_S

    def speed(self) -> float | None:
        """Vehicle time over wall time in the last few seconds (the lockstep pace actually achieved)."""
        if len(self.clock) < 2 or self.clock[-1][0] - self.clock[0][0] < 1.0:
            return None
        (w0, v0), (w1, v1) = self.clock[0], self.clock[-1]
        return (v1 - v0) / (w1 - w0)


class FleetStatus:
    """Per-vehicle state from pymavlink messages (``update(msg, now)``) and its rich table (``render(now)``)."""

    def __init__(self, sysids: list[int]) -> None:
        self.vehicles = {s: VehicleStatus(s) for s in sysids}

    def update(self, msg: Any, now: float) -> None:
        v = self.vehicles.get(msg.get_srcSystem())
        if v is None:
            return
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            hb = vehicle_status.autopilot_heartbeat(msg)
            if hb is not None:
                v.heartbeat = now
                v.mode = hb.mode or str(hb.custom_mode)
                v.armed = hb.armed
        elif kind == "SYS_STATUS":
            v.ready = vehicle_status.armable(msg)
        elif kind == "GLOBAL_POSITION_INT":
            v.rel_alt = msg.relative_alt / 1000.0
            v.vehicle_time = msg.time_boot_ms / 1000.0
            v.clock.append((now, v.vehicle_time))
            while v.clock and v.clock[0][0] < now - SPEED_WINDOW_S:
                v.clock.popleft()
        elif kind == "LOCAL_POSITION_NED":
            v.north_east = (msg.x, msg.y)
        elif kind == "MISSION_CURRENT":
            v.mission = (msg.seq, msg.total, msg.mission_state)

    def render(self, now: float) -> Table:
        t = Table(title="live status (Ctrl-C stops the fleet)", title_justify="left")
        for col in (
            "sysid",
            "mode",
            "armed",
            "armable",
            "alt m",
            "N, E m",
            "mission",
            "vehicle time",
            "pace",
            "heartbeat",
        ):
            t.add_column(col, justify="left" if col in ("mode", "mission") else "right")
        for v in self.vehicles.values():
            t.add_row(*_row(v, now))
        return t


def _row(v: VehicleStatus, now: float) -> tuple[Any, ...]:
    dash = "—"
    age = None if v.heartbeat is None else now - v.heartbeat
    if age is None:
        beat = Text("none yet", style="yellow")
    else:
        beat = Text(f"{age:.1f} s ago", style="bold red" if age > STALE_S else "")
    armed = dash if v.armed is None else Text("ARMED", style="bold red") if v.armed else Text("disarmed")
    ready = dash if v.ready is None else Text("yes", style="green") if v.ready else Text("no", style="yellow")
    if v.mission is None:
        mission = dash
    else:
        seq, total, state = v.mission
        mission = (
            "none"
            if total in (0, 0xFFFF)
            else "complete"
            if state == m.MISSION_STATE_COMPLETE
            else f"{seq + 1}/{total}"
        )
    ne = dash if v.north_east is None else f"{v.north_east[0]:.1f}, {v.north_east[1]:.1f}"
    speed = v.speed()
    return (
        str(v.sysid),
        v.mode or dash,
        armed,
        ready,
        dash if v.rel_alt is None else f"{v.rel_alt:.1f}",
        ne,
        mission,
        dash if v.vehicle_time is None else f"{v.vehicle_time:.0f} s",
        dash if speed is None else f"{speed:.2f}×",
        beat,
    )


# --- running ----------------------------------------------------------------------------------------------------


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


@contextlib.contextmanager
def _signals_stop() -> Iterator[None]:
    """SIGINT and SIGTERM stop the fleet (KeyboardInterrupt on the main thread), even where SIGINT was ignored
    when the process started (a shell's background job)."""
    previous = {sig: signal.signal(sig, _raise_interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _watch(stack: SitlStack, console: Console, live_view: bool) -> int:
    """Until a signal (KeyboardInterrupt) or a process's exit (then ExitCode.PROCESS_EXITED)."""
    status = FleetStatus([ep.vehicle_id for ep in stack.vehicles])
    assert stack.monitor_url is not None
    conn = mavutil.mavlink_connection(stack.monitor_url, source_system=254, source_component=190) if live_view else None
    view = Live(status.render(time.monotonic()), console=console, refresh_per_second=2) if live_view else None
    try:
        with view if view is not None else contextlib.nullcontext():
            last = 0.0
            while True:
                try:
                    stack.check_alive()
                except StackError as exc:
                    console.print(f"[red]error:[/] {exc}")
                    return ExitCode.PROCESS_EXITED
                if conn is None:
                    time.sleep(0.25)
                    continue
                select.select([conn.fd], [], [], 0.25)
                while (msg := conn.recv_match(blocking=False)) is not None:
                    status.update(msg, time.monotonic())
                now = time.monotonic()
                if view is not None and now - last >= 0.5:
                    view.update(status.render(now))
                    last = now
    finally:
        if conn is not None:
            conn.close()
        if view is not None and not console.is_terminal:
            console.line()  # the last frame has no newline of its own in a file or pipe


def _stop(stack: SitlStack, console: Console) -> dict[str, int]:
    """Stop and reap everything; signals are held off meanwhile (teardown has its own timeouts)."""
    held = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with console.status("stopping the fleet …"):
            codes = stack.close()
    finally:
        for sig, handler in held.items():
            signal.signal(sig, handler)
    log.info("processes exited: %s", codes)
    return codes


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(asctime)s sitl[%(process)d] %(levelname)s: %(message)s",
    )
    console = Console(stderr=args.json)
    try:
        stack = stack_from_args(args)
    except ValueError as exc:
        console.print(f"[red]error:[/] {exc}")
        return ExitCode.USAGE
    code: int = ExitCode.OK
    with _signals_stop():
        try:
            try:
                with console.status(f"starting {args.vehicles} vehicle(s) and waiting until they are armable …"):
                    stack.start()
                    stack.wait_healthy()
            except (StackError, OSError, ValueError) as exc:
                console.print(f"[red]error:[/] the fleet did not start: {exc}")
                code = ExitCode.NOT_HEALTHY
            else:
                if args.json:
                    print(json.dumps(endpoints(stack)), flush=True)
                console.print(endpoints_view(stack))
                code = _watch(stack, console, live_view=not args.json)
        except KeyboardInterrupt:
            code = ExitCode.OK
        finally:
            running = {name for name, p in stack.processes.items() if p.poll() is None}
            codes = _stop(stack, console)
    killed = sorted(name for name in running if codes.get(name) == -signal.SIGKILL)
    if killed:
        console.print(f"[yellow]had to kill:[/] {', '.join(killed)}")
        if code == ExitCode.OK:
            code = ExitCode.KILLED
    if code == ExitCode.OK:
        console.print(f"fleet stopped: {len(codes)} processes reaped")
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

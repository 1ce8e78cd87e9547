"""``python -m gcs``: a ground-station command line that speaks only MAVLink (any PX4-compatible vehicle).

Exit status: 0 success, 1 no vehicle answered, 2 bad arguments or file, 3 the vehicle refused (the reason is
printed: the MAV_RESULT or MAV_MISSION_RESULT), 4 the flight failed (mission not completed, vehicle lost or
left the commanded mode), 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from autopilot.common.exitcodes import ExitCode
from autopilot.common.geo import DEFAULT_HOME, GeoPoint
from autopilot.common.modes import Mode
from autopilot.common.scenario_file import PROFILES
from gcs import fencefile, live, missionfile
from gcs.link import CommandError, NoVehicleError, Vehicle, connect, m

DEFAULT_URL = "udpin:127.0.0.1:14550"
MODES = {mode.name.lower(): mode for mode in Mode}
BUILTIN = f"(built in: {', '.join(missionfile.builtin_names())})"
TYPES = {
    "mission": m.MAV_MISSION_TYPE_MISSION,
    "fence": m.MAV_MISSION_TYPE_FENCE,
    "rally": m.MAV_MISSION_TYPE_RALLY,
    "all": m.MAV_MISSION_TYPE_ALL,
}
AREAS_HELP = (
    "A .plan's geoFence (polygons with inclusion, circles, breachReturn) and rallyPoints go up with its mission "
    "(QGC writes both, empty ones clear the vehicle's). A plain-text areas file holds only a geofence and rally "
    "points, one per line: 'polygon inclusion|exclusion LAT LON LAT LON LAT LON ...' (3 or more vertices), "
    "'circle inclusion|exclusion LAT LON RADIUS_M', 'return LAT LON ALT_M', 'rally LAT LON ALT_M' (altitudes above "
    "home, '#' comments); it replaces the kinds it mentions. Bad lines are reported as file:line and the reason."
)


def _global_options(suppress: bool) -> argparse.ArgumentParser:
    """The options every command takes, before or after its (sub)command name.

    The top-level parser gets the real defaults; each subcommand parser gets ``argparse.SUPPRESS`` defaults, so
    it sets an option only when it is given after the subcommand: a value given before it is kept, and given on
    both sides the later one wins.
    """

    def default(value):
        return argparse.SUPPRESS if suppress else value

    parent = argparse.ArgumentParser(add_help=False)
    g = parent.add_argument_group("global options (before or after the command)")
    g.add_argument("--url", default=default(DEFAULT_URL), help=f"pymavlink connection string (default {DEFAULT_URL})")
    g.add_argument(
        "--sysid",
        type=int,
        default=default(None),
        help="talk to this vehicle only (default: the first autopilot heard; monitor: all)",
    )
    g.add_argument("--timeout", type=float, default=default(10.0), help="seconds to wait for the vehicle (default 10)")
    g.add_argument("--json", action="store_true", default=default(False), help="machine-readable output")
    return parent


class _Subcommand(argparse.ArgumentParser):
    """The parser of every subcommand: it also takes the global options (after the subcommand's name).

    Nested subcommands inherit it (``add_subparsers`` makes parsers of its own parser's class).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(parents=[_global_options(suppress=True)], **kwargs)


def build_parser() -> argparse.ArgumentParser:
    summary, exits = __doc__.replace("``", "").split("\n\n")[:2]
    p = argparse.ArgumentParser(
        prog="python -m gcs",
        description=summary + " " + exits.replace("\n", " "),
        parents=[_global_options(suppress=False)],
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Subcommand)
    sub.add_parser("heartbeat", help="wait for a vehicle's HEARTBEAT and show who it is")
    mis = sub.add_parser("mission", help="upload, download, clear or show a mission, geofence and rally points")
    msub = mis.add_subparsers(dest="action", required=True)
    up = msub.add_parser(
        "upload",
        help=f"upload a WPL 110, .plan (mission, geoFence, rallyPoints), areas or local x,y,z,heading file {BUILTIN}",
        description=AREAS_HELP,
    )
    up.add_argument("file")
    down = msub.add_parser(
        "download",
        help="download the vehicle's mission, geofence and rally points (print them, or write FILE)",
        description=AREAS_HELP,
    )
    down.add_argument("file", nargs="?")
    down.add_argument(
        "--format",
        choices=("wpl", "plan", "areas"),
        default="wpl",
        help="wpl: the mission only; plan: all three; areas: the geofence and rally points",
    )
    clr = msub.add_parser("clear", help="clear the vehicle's mission (or --type fence, rally, all)")
    clr.add_argument("--type", choices=tuple(TYPES), default="mission")
    show = msub.add_parser("show", help="show a mission, fence or rally file without a vehicle")
    show.add_argument("file")
    show.add_argument(
        "--home",
        default=f"{DEFAULT_HOME.lat},{DEFAULT_HOME.lon},{DEFAULT_HOME.alt}",
        help="lat,lon,alt for local files (default PX4 SITL's)",
    )
    par = sub.add_parser("param", help="list, get, set, save or load parameters")
    psub = par.add_subparsers(dest="action", required=True)
    psub.add_parser("list", help="all parameters")
    g = psub.add_parser("get", help="one parameter")
    g.add_argument("name")
    s = psub.add_parser("set", help="set one parameter (the vehicle's echo is checked)")
    s.add_argument("name")
    s.add_argument("value", type=float)
    sv = psub.add_parser(
        "save",
        help="write all parameters to FILE: QGC's tab-separated rows for a .params file "
        "(sysid, compid, name, value, type), NAME VALUE rows otherwise",
    )
    sv.add_argument("file")
    ld = psub.add_parser("load", help="set every parameter of FILE (QGC .params rows or NAME VALUE rows)")
    ld.add_argument("file")
    lg = sub.add_parser("log", help="the vehicle's flight logs (ULog): list, download, erase")
    lsub = lg.add_subparsers(dest="action", required=True)
    lsub.add_parser("list", help="the logs on the vehicle")
    ldl = lsub.add_parser("download", help="download log ID (default: the newest) into FILE")
    ldl.add_argument("id", nargs="?", type=int, help="log id from 'log list' (default: the newest)")
    ldl.add_argument("-o", "--out", type=Path, help="file or folder to write (default: log_<id>.ulg here)")
    lsub.add_parser("erase", help="erase every log on the vehicle (but the one being written)")
    ftp = sub.add_parser("ftp", help="MAVLink FTP: list a folder, get or put a file")
    fsub = ftp.add_subparsers(dest="action", required=True)
    fls = fsub.add_parser("ls", help="list a folder of the vehicle (default /)")
    fls.add_argument("path", nargs="?", default="/")
    fget = fsub.add_parser("get", help="download REMOTE into LOCAL (default: its name, here)")
    fget.add_argument("remote")
    fget.add_argument("local", nargs="?", type=Path)
    fput = fsub.add_parser("put", help="upload LOCAL as REMOTE (a folder ending in / keeps the name)")
    fput.add_argument("local", type=Path)
    fput.add_argument("remote")
    sub.add_parser("arm", help="arm")
    dis = sub.add_parser("disarm", help="disarm (--force in flight)")
    dis.add_argument("--force", action="store_true")
    to = sub.add_parser("takeoff", help="take off to ALT m above home (default: the vehicle's MIS_TAKEOFF_ALT)")
    to.add_argument("alt", nargs="?", type=float)
    sub.add_parser("land", help="land where the vehicle is")
    sub.add_parser("rtl", help="return to launch")
    mode = sub.add_parser("mode", help="change the flight mode (PX4 custom modes)")
    mode.add_argument("name", choices=sorted(MODES))
    fly = sub.add_parser("fly", help="upload MISSION, arm, fly it to the end, land and disarm (exit 0 = success)")
    fly.add_argument("file", metavar="MISSION", help=f"WPL 110, .plan or local x,y,z,heading file {BUILTIN}")
    fly.add_argument(
        "--sitl",
        action="store_true",
        help="start simulator + autopilot on free loopback ports first, stop them afterwards",
    )
    fly.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="with --sitl: lockstep pace, multiple of real time (default 1; keep ≤ 5)",
    )
    fly.add_argument("--realtime", action="store_true", help="with --sitl: wall-clock simulation, not lockstep")
    fly.add_argument("--controller", choices=("asmc", "pd"), help="with --sitl: attitude controller")
    fly.add_argument(
        "--profile",
        choices=PROFILES,
        help="with --sitl: the vehicle's profile (default paper for the paper's mission, else px4)",
    )
    fly.add_argument(
        "--report",
        type=Path,
        metavar="DIR",
        help="write mission.json, flight.tlog and telemetry.png (with --sitl also the simulator's "
        "summary.json, log.npz and figure.png) to DIR",
    )
    fly.add_argument("--mission-timeout", type=float, default=900.0, help="wall seconds for the flight (900)")
    mon = sub.add_parser(
        "monitor",
        help="live dashboard: mode, link, attitude vs target, position, mission, ASMC; "
        "a row per vehicle when several share the link (--sysid N: one's dashboard)",
    )
    mon.add_argument("--duration", type=float, help="stop after this many seconds (default: Ctrl-C)")
    att = sub.add_parser("attitude", help="stream SET_ATTITUDE_TARGET in OFFBOARD; Ctrl-C or the end → HOLD")
    att.add_argument("--roll", type=float, default=0.0, help="deg (default 0)")
    att.add_argument("--pitch", type=float, default=0.0, help="deg (default 0)")
    att.add_argument("--yaw", type=float, help="deg from north (default: the current heading)")
    att.add_argument("--thrust", type=float, help="0-1 collective thrust (default: the vehicle's MPC_THR_HOVER)")
    att.add_argument("--profile", choices=("fixed", "step", "sine"), default="fixed")
    att.add_argument("--axis", choices=("roll", "pitch", "yaw"), default="roll", help="axis of step/sine")
    att.add_argument("--amplitude", type=float, default=5.0, help="deg of step/sine (default 5)")
    att.add_argument("--period", type=float, default=4.0, help="s of vehicle time per step/sine cycle (4)")
    att.add_argument("--duration", type=float, help="s of vehicle time (default: until Ctrl-C)")
    att.add_argument("--rate", type=float, default=50.0, help="setpoints per second (default 50)")
    att.add_argument("--arm", action="store_true", help="arm first if disarmed")
    rec = sub.add_parser("record", help="record everything received into a .tlog (mavlogdump.py reads it)")
    rec.add_argument("file", type=Path)
    rec.add_argument("--duration", type=float, help="stop after this many seconds (default: Ctrl-C)")
    rec.add_argument(
        "--rate", type=float, metavar="HZ", help="ask for the streams `plot` draws at HZ (default: the vehicle's rates)"
    )
    plot = sub.add_parser(
        "plot", help="the paper's Fig. 2 panels from a .tlog, a .ulg, a log.npz or a report directory"
    )
    plot.add_argument("input", type=Path)
    plot.add_argument("-o", "--out", type=Path, help="PNG to write (default: INPUT with .png)")
    plot.add_argument("--title", help="figure title (default: the file name)")
    return p


def _items_table(items, title: str) -> Table:
    t = Table(title=title)
    for col in ("seq", "command", "frame", "lat / x", "lon / y", "alt / z", "p1", "p2", "p4"):
        t.add_column(col, justify="right")
    for it in items:
        name = m.enums["MAV_CMD"][it.command].name if it.command in m.enums["MAV_CMD"] else str(it.command)
        scale = 1e-7 if it.frame in missionfile.GLOBAL_FRAMES else 1e-4
        cells = (
            it.seq,
            name.removeprefix("MAV_CMD_"),
            it.frame,
            f"{it.x * scale:.7f}",
            f"{it.y * scale:.7f}",
            f"{it.z:.2f}",
            f"{it.param1:g}",
            f"{it.param2:g}",
            f"{it.param4:g}",
        )
        t.add_row(*(str(c) for c in cells))
    return t


def _item_json(it) -> dict:
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in it._asdict().items()}


def run(args: argparse.Namespace, console: Console) -> int:
    if args.command == "fly":
        return live.fly(args, console)
    if args.command == "plot":
        return _plot(args, console)
    if args.command == "mission" and args.action == "show":
        try:
            lat, lon, alt = (float(v) for v in args.home.split(","))
            items = missionfile.load(args.file, GeoPoint(lat, lon, alt))
            fr = missionfile.load_fence_rally(args.file)
        except ValueError as exc:  # MissionFileError is a ValueError
            console.print(f"[red]error:[/] {exc}")
            return ExitCode.USAGE
        if args.json:
            # a plain list for a file with a mission only (the shape scripts reading a mission expect); an object
            # when it carries a fence or rally
            if not fr.fence and not fr.rally:
                print(json.dumps([_item_json(it) for it in items]))
            else:
                print(
                    json.dumps(
                        {
                            "mission": [_item_json(it) for it in items],
                            "fence": [_item_json(it) for it in fr.fence or []],
                            "rally": [_item_json(it) for it in fr.rally or []],
                        }
                    )
                )
        else:
            if items or not (fr.fence or fr.rally):
                console.print(_items_table(items, args.file))
            for name, part in (("geofence", fr.fence), ("rally points", fr.rally)):
                if part:
                    console.print(_items_table(part, f"{args.file} {name}"))
        return ExitCode.OK
    if args.command == "mission" and args.action == "upload":
        try:  # a bad file fails before any vehicle is needed (local rows are converted again with its home)
            missionfile.load(args.file, DEFAULT_HOME)
            missionfile.load_fence_rally(args.file)
        except missionfile.MissionFileError as exc:
            console.print(f"[red]error:[/] {exc}")
            return ExitCode.USAGE
    try:
        with console.status(f"waiting for a vehicle on {args.url} …", spinner="dots"):
            v = connect(args.url, args.sysid, args.timeout)
    except NoVehicleError as exc:
        console.print(f"[red]error:[/] {exc}")
        return ExitCode.NO_VEHICLE
    try:
        return _vehicle_command(args, v, console)
    except NoVehicleError as exc:
        console.print(f"[red]error:[/] {exc}")
        return ExitCode.NO_VEHICLE
    except CommandError as exc:
        console.print(f"[red]refused:[/] {exc}" + (f" ({v.texts[-1]})" if v.texts else ""))
        return ExitCode.REFUSED
    finally:
        v.conn.close()


def _heartbeat(v: Vehicle) -> dict:
    hb = v.recv(["HEARTBEAT"], 5.0)
    if hb is None:
        raise NoVehicleError(f"vehicle {v.sysid} stopped sending HEARTBEAT")
    mode = Mode.from_custom_mode(hb.custom_mode) if hb.autopilot == m.MAV_AUTOPILOT_PX4 else None
    return {
        "autopilot": m.enums["MAV_AUTOPILOT"][hb.autopilot].name,
        "type": m.enums["MAV_TYPE"][hb.type].name,
        "armed": bool(hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED),
        "custom_mode": hb.custom_mode,
        "mode": mode.name if mode else None,
        "system_status": m.enums["MAV_STATE"][hb.system_status].name,
    }


def _progress(bar: Any, task: Any) -> Callable[[int, int], None]:
    def update(done: int, n: int) -> None:
        bar.update(task, completed=done, total=n)

    return update


def _mission(args: argparse.Namespace, v: Vehicle, console: Console, out: dict) -> int | None:
    from gcs import mission_transfer as mt

    try:
        if args.action == "upload":
            try:
                kind = missionfile.detect_name(args.file)
                items = missionfile.load(args.file, v.home() if kind == "rows" else None)
                fr = missionfile.load_fence_rally(args.file)
            except missionfile.MissionFileError as exc:
                console.print(f"[red]error:[/] {exc}")
                return ExitCode.USAGE
            parts = [] if kind == "areas" else [("mission", items, m.MAV_MISSION_TYPE_MISSION)]
            parts += [
                (name, part, TYPES[name])
                for name, part in (("fence", fr.fence), ("rally", fr.rally))
                if part is not None
            ]
            with live.progress_bar(console) as bar:
                for name, part, mtype in parts:
                    task = bar.add_task(f"uploading {name}", total=len(part))
                    mt.upload(v, part, _progress(bar, task), mtype)
            for name, part, _ in parts:
                out["uploaded" if name == "mission" else f"{name}_uploaded"] = len(part)
        elif args.action == "download":
            got = {}
            with live.progress_bar(console) as bar:
                for name in ("mission", "fence", "rally"):
                    task = bar.add_task(f"downloading {name}", total=None)
                    got[name] = mt.download(v, _progress(bar, task), TYPES[name])
            items, fence, rally = got["mission"], got["fence"], got["rally"]
            if args.file:
                if args.format == "wpl":
                    missionfile.save_wpl(args.file, items, v.home())
                    if fence or rally:
                        console.print(
                            f"note: {len(fence)} fence items and {len(rally)} rally points are not in "
                            "a WPL file (use --format plan or areas)"
                        )
                elif args.format == "plan":
                    missionfile.save_plan(args.file, items, v.home(), fence, rally)
                else:
                    fencefile.save_areas(args.file, fence, rally)
            out.update(
                downloaded=len(items),
                items=[_item_json(it) for it in items],
                fence=[_item_json(it) for it in fence],
                rally=[_item_json(it) for it in rally],
            )
            if not args.json and not args.file:
                console.print(_items_table(items, f"vehicle {v.sysid} mission"))
                for title, part in (("geofence", fence), ("rally points", rally)):
                    if part:
                        console.print(_items_table(part, f"vehicle {v.sysid} {title}"))
        else:
            mt.clear(v, TYPES[args.type])
            out["cleared"] = args.type
    except mt.MissionTransferError as exc:
        console.print(f"[red]refused:[/] {exc}")
        return ExitCode.REFUSED
    return None


def _param(args: argparse.Namespace, v: Vehicle, console: Console, out: dict) -> int | None:
    from gcs import params_client as pc

    try:
        if args.action in ("list", "save"):
            with live.progress_bar(console) as bar:
                task = bar.add_task("reading parameters", total=None)
                params = pc.list_all(v, lambda done, n: bar.update(task, completed=done, total=n))
            out["params"] = {n: val for n, (val, _) in sorted(params.items())}
            if args.action == "save":
                pc.save(args.file, params, v.sysid, v.compid)
                out.pop("params")
                out["saved"] = len(params)
            elif not args.json:
                t = Table(title=f"vehicle {v.sysid} parameters")
                t.add_column("name")
                t.add_column("value", justify="right")
                for n, val in out["params"].items():
                    t.add_row(n, f"{val:g}")
                console.print(t)
        elif args.action == "get":
            out[args.name] = pc.get(v, args.name)[0]
        elif args.action == "set":
            out[args.name] = pc.set_(v, args.name, args.value)
        else:
            try:
                rows = pc.read_file(args.file)
            except (OSError, ValueError) as exc:
                console.print(f"[red]error:[/] {exc}")
                return ExitCode.USAGE
            for name, value in rows:
                pc.set_(v, name, value)
            out["loaded"] = len(rows)
    except pc.ParamClientError as exc:
        console.print(f"[red]refused:[/] {exc}")
        return ExitCode.REFUSED
    return None


def _plot(args: argparse.Namespace, console: Console) -> int:
    try:
        from gcs import plot
    except ImportError as exc:  # pragma: no cover - the optional plots extra
        console.print(f"[red]error:[/] plotting needs matplotlib: {exc} (install the 'plots' extra)")
        return ExitCode.USAGE
    out = args.out or args.input.with_suffix(".png") if args.input.is_file() else args.out or args.input / "plot.png"
    try:
        panels = plot.plot(args.input, out, title=args.title)
    except ValueError as exc:  # PlotError
        console.print(f"[red]error:[/] {exc}")
        return ExitCode.USAGE
    if args.json:
        print(json.dumps({"png": str(out), "panels": panels}))
    else:
        console.print(f"wrote [bold]{out}[/] ({', '.join(panels)}) [green]ok")
    return ExitCode.OK


def _log(args: argparse.Namespace, v: Vehicle, console: Console, out: dict) -> int | None:
    from gcs import logs_client as lc

    try:
        if args.action == "erase":
            lc.erase(v)
            out["erased"] = True
            return None
        entries = lc.entries(v)
        if args.action == "list":
            out["logs"] = [e._asdict() for e in entries]
            if not args.json:
                t = Table(title=f"vehicle {v.sysid} logs")
                for col in ("id", "size", "time (UTC)"):
                    t.add_column(col, justify="right")
                for e in entries:
                    when = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(e.time_utc)) if e.time_utc else "-"
                    t.add_row(str(e.id), f"{e.size:,}", when)
                console.print(t)
            return None
        if not entries:
            console.print("[red]error:[/] the vehicle has no logs")
            return ExitCode.REFUSED
        wanted = entries[-1] if args.id is None else next((e for e in entries if e.id == args.id), None)
        if wanted is None:
            console.print(f"[red]error:[/] no log {args.id} (ids {entries[0].id}..{entries[-1].id})")
            return ExitCode.USAGE
        target = args.out or Path(f"log_{wanted.id}.ulg")
        if target.is_dir():
            target = target / f"log_{wanted.id}.ulg"
        start = time.monotonic()
        with live.progress_bar(console) as bar:
            task = bar.add_task(f"log {wanted.id}", total=wanted.size)
            lc.download(v, wanted, target, lambda done, n: bar.update(task, completed=done, total=n))
        seconds = max(time.monotonic() - start, 1e-6)
        out.update(file=str(target), bytes=wanted.size, kB_per_s=round(wanted.size / 1e3 / seconds, 1))
    except lc.LogClientError as exc:
        console.print(f"[red]error:[/] {exc}")
        return ExitCode.NO_VEHICLE
    return None


def _ftp(args: argparse.Namespace, v: Vehicle, console: Console, out: dict) -> int | None:
    from gcs.ftp_client import FtpClient, FtpClientError

    ftp = FtpClient(v)
    try:
        ftp.reset()
        if args.action == "ls":
            items = ftp.list(args.path)
            out["entries"] = [e._asdict() for e in items]
            if not args.json:
                t = Table(title=f"vehicle {v.sysid}: {args.path}")
                t.add_column("name")
                t.add_column("size", justify="right")
                for e in items:
                    t.add_row(e.name + ("/" if e.is_dir else ""), "" if e.is_dir else f"{e.size:,}")
                console.print(t)
        elif args.action == "get":
            local = args.local or Path(args.remote.rstrip("/").rsplit("/", 1)[-1].split("?", 1)[0] or "download")
            if local.is_dir():
                local = local / args.remote.rstrip("/").rsplit("/", 1)[-1].split("?", 1)[0]
            out.update(file=str(local), bytes=ftp.get(args.remote, local))
        else:
            if not args.local.is_file():
                console.print(f"[red]error:[/] {args.local}: no such file")
                return ExitCode.USAGE
            remote = args.remote + args.local.name if args.remote.endswith("/") else args.remote
            out.update(remote=remote, bytes=ftp.put(args.local, remote))
    except FtpClientError as exc:
        console.print(f"[red]refused:[/] {exc}")
        return ExitCode.REFUSED
    return None


FILE_COMMANDS = {"log": _log, "ftp": _ftp}
LONG_RUNNING = {"monitor": live.monitor, "attitude": live.attitude, "record": live.record}


def _vehicle_command(args: argparse.Namespace, v: Vehicle, console: Console) -> int:
    if args.command in LONG_RUNNING:
        return LONG_RUNNING[args.command](args, v, console)
    out: dict = {"sysid": v.sysid}
    if args.command == "param":
        code = _param(args, v, console, out)
        if code is not None:
            return code
        if args.action == "list" and not args.json:
            return ExitCode.OK
    if args.command in ("log", "ftp") and args.action in ("list", "ls") and not args.json:
        code = FILE_COMMANDS[args.command](args, v, console, out)
        return ExitCode.OK if code is None else code
    if args.command == "heartbeat":
        out.update(_heartbeat(v))
    elif args.command == "mission":
        code = _mission(args, v, console, out)
        if code is not None:
            return code
    elif args.command in FILE_COMMANDS:
        code = FILE_COMMANDS[args.command](args, v, console, out)
        if code is not None:
            return code
    elif args.command == "arm":
        v.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    elif args.command == "disarm":
        v.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if args.force else 0)
    elif args.command == "takeoff":
        v.command(m.MAV_CMD_NAV_TAKEOFF, *([math.nan] * 6), args.alt if args.alt is not None else math.nan)
    elif args.command == "land":
        v.command(m.MAV_CMD_NAV_LAND)
    elif args.command == "rtl":
        v.command(m.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    elif args.command == "mode":
        main, sub = MODES[args.name].value
        v.command(m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)
    if args.json:
        print(json.dumps(out))
    elif args.command == "heartbeat":
        t = Table(title="vehicle", show_header=False)
        for k, val in out.items():
            t.add_row(k, str(val))
        console.print(t)
    elif not (args.command == "mission" and args.action == "download" and not args.file):
        console.print(" ".join(f"{k}={val}" for k, val in out.items() if k not in ("items", "params")) + " [green]ok")
    return ExitCode.OK


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    # soft_wrap: a message is one line however long its path, so `file:line: reason` stays greppable in a log
    console = Console(stderr=args.json, soft_wrap=True)
    try:
        return run(args, console)
    except KeyboardInterrupt:
        console.print("interrupted")
        return ExitCode.INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

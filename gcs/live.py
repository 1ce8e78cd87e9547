"""The long-running commands (fly, monitor, attitude, record) with their live views; each returns an exit code.

They share the conventions of ``gcs.cli``: rich on the console (stderr under ``--json``), the JSON result on
stdout, and the exit codes defined there.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.live import Live
from rich.progress import BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from autopilot.common.exitcodes import ExitCode
from autopilot.common.geo import DEFAULT_HOME
from autopilot.common.scenario_file import DEFAULT_PROFILE
from gcs import missionfile
from gcs.link import CommandError, NoVehicleError, Vehicle, connect, m
from gcs.tlog import TlogWriter

log = logging.getLogger("gcs")
NO_GCS_NOTE = " (left without a ground station, a PX4 vehicle flies its NAV_DLL_ACT failsafe after COM_DL_LOSS_T)"


def progress_bar(console: Console) -> Progress:
    return Progress(
        SpinnerColumn(),
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=False,
    )


def _hold(v: Vehicle, console: Console) -> None:
    from autopilot.common.modes import Mode

    main, sub = Mode.HOLD.value
    try:
        v.command(m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, retries=2, timeout=0.5)
        console.print("interrupted: the vehicle is in [bold]HOLD[/]" + NO_GCS_NOTE)
    except CommandError as exc:
        console.print(f"[red]interrupted, and HOLD was refused:[/] {exc}")


# --- fly -------------------------------------------------------------------------------------------------------


REPORT_FILES = ("mission.json", "flight.tlog", "telemetry.png", "summary.json", "log.npz", "figure.png")


class _Stop(Exception):  # noqa: N818 - control flow: end the command with this exit code and message
    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code = code


def fly(args: argparse.Namespace, console: Console) -> int:
    from gcs import flight, mission_transfer

    state: dict = {"url": args.url, "v": None, "stack": None, "tlog": None, "result": None}
    try:
        code = _fly(args, console, state)
        reason = state["result"].reason if state["result"] else ""
    except _Stop as exc:
        code, reason = exc.code, str(exc)
        console.print(f"[red]{'refused' if code == ExitCode.REFUSED else 'error'}:[/] {reason}")
    except (CommandError, mission_transfer.MissionTransferError) as exc:
        v = state["v"]
        code, reason = ExitCode.REFUSED, str(exc) + (f" ({v.texts[-1]})" if v and v.texts else "")
        console.print(f"[red]refused:[/] {reason}")
    except flight.FlightError as exc:
        code, reason = ExitCode.FLIGHT_FAILED, str(exc)
        console.print(f"[red]flight failed:[/] {reason}")
    except KeyboardInterrupt:
        code, reason = ExitCode.INTERRUPTED, "interrupted"
        if state["v"] is not None:
            _hold(state["v"], console)
    finally:
        _fly_cleanup(state, console)
    v, result = state["v"], state["result"]
    out = {
        "sysid": v.sysid if v else None,
        "url": state["url"],
        "exit_code": code,
        **(result.as_dict() if result else {"ok": False, "reason": reason}),
    }
    if args.report and code != ExitCode.USAGE:
        out["report"] = _write_report(args.report, out, console, sim_files=args.sitl)
    if args.json:
        print(json.dumps(out))
    elif result is not None:
        console.print(_result_table(out, args.report))
    return code


def sitl_profile(args: argparse.Namespace) -> str:
    """The profile of ``fly --sitl``'s vehicle: the paper's mission is flown as the paper flies it (``make demo``),
    anything else as PX4 SITL would, unless ``--profile`` says."""
    return args.profile or ("paper" if args.file == "paper" else DEFAULT_PROFILE)


def _fly(args: argparse.Namespace, console: Console, state: dict) -> int:
    from gcs import flight

    items = None
    try:
        if missionfile.detect_name(args.file) != "rows":
            items = missionfile.load(args.file, None)
        else:
            missionfile.load(args.file, DEFAULT_HOME)  # check the file before starting anything
    except missionfile.MissionFileError as exc:
        raise _Stop(ExitCode.USAGE, str(exc)) from None
    if args.speed is not None and not args.speed > 0:
        raise _Stop(ExitCode.USAGE, "--speed must be positive")
    report: Path | None = args.report
    if report:
        try:
            report.mkdir(parents=True, exist_ok=True)
            for name in REPORT_FILES:  # a report describes one flight: nothing of an earlier one may stay
                (report / name).unlink(missing_ok=True)
        except OSError as exc:
            raise _Stop(ExitCode.USAGE, f"cannot write the report to {report}: {exc.strerror}") from None
    if args.sitl:
        from sim.stack import SitlStack, StackError

        stack = SitlStack(
            speed=args.speed,
            realtime=args.realtime,
            controller=args.controller,
            out=report,
            log_dir=report / "processes" if report else None,
            profile=sitl_profile(args),
        )
        state["stack"] = stack
        try:
            with console.status(
                "starting simulator and autopilot (" + ("real time" if args.realtime else "Zenoh lockstep") + ") …"
            ):
                stack.start()
                stack.wait_healthy()
        except (StackError, OSError) as exc:
            raise _Stop(ExitCode.NO_VEHICLE, f"the SITL stack did not start: {exc}") from None
        ep = stack.vehicles[0]
        state["url"] = ep.gcs_url
        console.print(f"SITL up: vehicle 1 on [bold]{ep.gcs_url}[/] (API {ep.api_url}), Zenoh {ep.zenoh_endpoint}")
    try:
        with console.status(f"waiting for a vehicle on {state['url']} …", spinner="dots"):
            v = state["v"] = connect(state["url"], args.sysid, args.timeout)
    except NoVehicleError as exc:
        raise _Stop(ExitCode.NO_VEHICLE, str(exc)) from None
    if report:
        try:
            tlog = state["tlog"] = TlogWriter(report / "flight.tlog")
        except OSError as exc:
            raise _Stop(ExitCode.USAGE, f"cannot write {report / 'flight.tlog'}: {exc.strerror}") from None
        v.record(tlog.write)
        _request_plot_streams(v, console)
    if items is None:
        try:
            items = missionfile.load(args.file, v.home())
        except NoVehicleError as exc:
            raise _Stop(ExitCode.NO_VEHICLE, f"{exc}: a local x, y, z, heading mission needs it") from None
    with progress_bar(console) as progress:
        task = progress.add_task("starting", total=len(items))

        def on_stage(name: str, done: int, total: int) -> None:
            progress.update(task, description=name, completed=done, total=total or len(items))

        result = state["result"] = flight.fly(v, items, on_stage, mission_timeout=args.mission_timeout)
    return ExitCode.OK if result.ok else ExitCode.FLIGHT_FAILED


def _request_plot_streams(v: Vehicle, console: Console, hz: float | None = None) -> None:
    from gcs.plot import PLOT_STREAMS

    refused = [m.mavlink_map[i].msgname for i, rate in PLOT_STREAMS.items() if not v.request_rate(i, hz or rate)]
    if refused:
        console.print(f"[yellow]the vehicle kept its default rates for {', '.join(refused)}")


def _fly_cleanup(state: dict, console: Console) -> None:
    if state["v"] is not None:
        state["v"].conn.close()
    if state["tlog"] is not None:
        state["tlog"].close()
    if state["stack"] is not None:
        with console.status("stopping simulator and autopilot (the simulator writes its report) …"):
            codes = state["stack"].close()
        log.info("SITL processes exited: %s", codes)


def _write_report(report: Path, out: dict, console: Console, sim_files: bool) -> list[str]:
    written = []
    try:
        (report / "mission.json").write_text(json.dumps(out, indent=2) + "\n")
        written.append("mission.json")
    except OSError as exc:
        console.print(f"[yellow]mission.json not written:[/] {exc.strerror}")
    tlog = report / "flight.tlog"
    if tlog.exists() and tlog.stat().st_size:
        written.append("flight.tlog")
        try:
            from gcs import plot

            plot.plot(tlog, report / "telemetry.png", title="flight telemetry")
            written.append("telemetry.png")
        except (ValueError, OSError) as exc:  # PlotError (also: matplotlib missing), disk full
            console.print(f"[yellow]telemetry.png skipped:[/] {exc}")
    if sim_files:
        written += [n for n in ("summary.json", "log.npz", "figure.png") if (report / n).exists()]
    return written


def _result_table(out: dict, report: Path | None) -> Table:
    ok = out.get("ok")
    t = Table(title="mission " + ("[green]completed" if ok else "[red]failed"), show_header=False)
    t.add_column("what", style="bold")
    t.add_column("value")
    t.add_row("result", out.get("reason", ""))
    for r in out.get("reached", []):
        at, since = r["vehicle_time_s"], r["after_start_s"]
        t.add_row(
            f"item {r['seq']}",
            "reached" + (f" {since:.2f} s after the start (vehicle time {at:.2f} s)" if since is not None else ""),
        )
    if out.get("wall_seconds"):
        t.add_row("wall time", f"{out['wall_seconds']:.1f} s")
    if report:
        try:
            s = json.loads((report / "summary.json").read_text()) if "summary.json" in out.get("report", []) else {}
        except (OSError, ValueError):
            s = {}
        if s:
            e = s.get("attitude_error_deg")
            if e:
                t.add_row("attitude error (truth)", f"rms {e['rms']:.3f}°, max {e['max']:.3f}°")
            if s.get("ka_final"):
                t.add_row("Ka final", ", ".join(f"{k:.5f}" for k in s["ka_final"]))
            if s.get("final_position"):
                t.add_row("final position (ENU)", "({:.3f}, {:.3f}, {:.3f}) m".format(*s["final_position"]))
        t.add_row("report", f"{report}/ ({', '.join(out.get('report', []))})")
    return t


# --- monitor ---------------------------------------------------------------------------------------------------


def monitor(args: argparse.Namespace, v: Vehicle, console: Console) -> int:
    from gcs.dashboard import Dashboard
    from gcs.fleet_dashboard import FleetDashboard

    # --sysid: that vehicle's dashboard; else every vehicle heard on the link (one heard: its dashboard)
    dash = Dashboard(v.sysid) if args.sysid is not None else FleetDashboard(v.sysid)
    deadline = None if args.duration is None else time.monotonic() + args.duration
    try:
        with Live(dash.render(), console=console, refresh_per_second=4, transient=False) as live:
            last = 0.0
            while deadline is None or time.monotonic() < deadline:
                msg = v.next_message(0.1)
                now = time.monotonic()
                if msg is not None:
                    dash.update(msg, now)
                if now - last >= 0.25:
                    live.update(dash.render())
                    last = now
            live.update(dash.render())
    except KeyboardInterrupt:
        pass
    if args.json:
        print(json.dumps(dash.snapshot()))
    return ExitCode.OK


# --- attitude --------------------------------------------------------------------------------------------------


def attitude(args: argparse.Namespace, v: Vehicle, console: Console) -> int:
    from gcs import attitude as att
    from gcs import params_client
    from gcs.flight import FlightError

    thrust = args.thrust
    if thrust is None:
        try:
            thrust = params_client.get(v, "MPC_THR_HOVER")[0]
        except params_client.ParamClientError:
            thrust = 0.5
    try:
        profile = att.AttitudeProfile(
            args.roll, args.pitch, args.yaw, thrust, args.profile, args.axis, args.amplitude, args.period
        )
        if not args.rate > 2.0:
            raise ValueError("--rate must exceed 2 Hz (PX4 leaves OFFBOARD below that)")
    except ValueError as exc:
        console.print(f"[red]error:[/] {exc}")
        return ExitCode.USAGE
    table: dict[str, Any] = {"t": 0.0}

    def view(t: float, sp, st) -> None:
        table.update(t=t, target=sp, mode=st.mode_name, armed=st.armed)

    def render() -> Table:
        t = Table(title=f"vehicle {v.sysid} · {args.profile} attitude · {table.get('mode', '—')}")
        for col in ("t (s)", "roll°", "pitch°", "yaw°", "thrust"):
            t.add_column(col, justify="right")
        sp = table.get("target")
        if sp:
            t.add_row(f"{table['t']:.2f}", *(f"{x:.1f}" for x in sp[:3]), f"{sp[3]:.3f}")
        return t

    flown = 0.0
    code = ExitCode.OK
    status: dict = {}
    try:
        with Live(render(), console=console, refresh_per_second=4, get_renderable=render):
            flown = att.stream(v, profile, args.duration, args.rate, args.arm, on_tick=view, status=status)
    except KeyboardInterrupt:
        flown = table["t"]
        if status["hold"] is None:
            console.print("stopped before OFFBOARD was entered: the vehicle's mode is unchanged")
        elif status["hold"]:
            console.print("stopped: the vehicle is in [bold]HOLD[/]" + NO_GCS_NOTE)
        else:
            console.print("[red]stopped, but the vehicle did not confirm HOLD[/]")
            code = ExitCode.REFUSED
    except FlightError as exc:
        console.print(f"[red]error:[/] {exc}")
        code = ExitCode.FLIGHT_FAILED
    if args.json:
        print(
            json.dumps(
                {"sysid": v.sysid, "profile": args.profile, "flown_s": round(flown, 3), "ok": code == ExitCode.OK}
            )
        )
    elif code == ExitCode.OK:
        console.print(f"flew {flown:.1f} s of {args.profile} attitude targets; vehicle in HOLD [green]ok")
    return code


# --- record ----------------------------------------------------------------------------------------------------


def record(args: argparse.Namespace, v: Vehicle, console: Console) -> int:
    try:
        tlog = TlogWriter(args.file)
    except OSError as exc:
        console.print(f"[red]error:[/] cannot write {args.file}: {exc.strerror}")
        return ExitCode.USAGE
    v.record(tlog.write)
    if args.rate:
        _request_plot_streams(v, console, args.rate)
    t0 = time.monotonic()
    deadline = None if args.duration is None else t0 + args.duration
    try:
        with console.status(f"recording to {args.file} …") as status:
            last = t0
            while deadline is None or time.monotonic() < deadline:
                v.next_message(0.1)
                if time.monotonic() - last > 0.5:
                    last = time.monotonic()
                    status.update(f"recording to {args.file}: {tlog.count} messages, {tlog.count / (last - t0):.0f}/s")
    except KeyboardInterrupt:
        pass
    finally:
        tlog.close()
    dt = time.monotonic() - t0
    out = {"file": str(args.file), "messages": tlog.count, "seconds": round(dt, 2)}
    if args.json:
        print(json.dumps(out))
    else:
        console.print(f"recorded {tlog.count} messages in {dt:.1f} s to {args.file} [green]ok")
    return ExitCode.OK

"""``python -m sim``: the simulator process, its autopilot launcher, and the in-process scenario runner.

python -m sim [--scenario paper] [--spawn-autopilot] [--out DIR] ...   plant process over Zenoh
python -m sim run SCENARIO [--controller asmc|pd] [--out DIR]          plant + controller in one process
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

from rich.console import Console
from rich.table import Table

from autopilot.common.exitcodes import ExitCode
from autopilot.common.scenario_file import CONTROLLERS, FEEDBACK, TURBULENCE
from autopilot.common.simlink import keys, transport
from sim.stack import die_with_parent, stop_process

log = logging.getLogger("sim")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", choices=CONTROLLERS, help="attitude controller (default: the scenario's)")
    p.add_argument("--feedback", choices=FEEDBACK, help="state feedback (default: the scenario's)")
    p.add_argument("--out", type=Path, help="directory for summary.json, log.npz and figure.png")
    p.add_argument("--no-figure", action="store_true", help="skip figure.png")
    p.add_argument("--json", action="store_true", help="print the summary as JSON instead of a table")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv for debug)")
    add_wind_arguments(p)


def add_wind_arguments(p: argparse.ArgumentParser) -> None:
    """--wind and --turbulence, over the scenario's [wind] table (docs/vehicle-model.md §2.6)."""
    p.add_argument(
        "--wind",
        metavar="N,E,D|SPEED/FROM",
        help="steady wind: the air's NED velocity in m/s, or speed (m/s) and the direction it blows "
        "from (deg, clockwise from north), e.g. 5/270 (default: the scenario's; none)",
    )
    p.add_argument(
        "--turbulence",
        choices=TURBULENCE,
        help="Dryden turbulence intensity, MIL-F-8785C (default: the scenario's; none)",
    )


def build_run_parser() -> argparse.ArgumentParser:
    run = argparse.ArgumentParser(
        prog="python -m sim run",
        description="Fly a scenario in one process (plant + flight controller, no Zenoh, no MAVLink) and write "
        "summary.json, log.npz and figure.png. Exit status: 0 all waypoints reached with valid rotor commands, "
        "1 flight failed, 2 bad arguments or scenario.",
    )
    run.add_argument("scenario", help="built-in scenario name ('paper') or a TOML scenario file")
    _common(run)
    return run


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m sim",
        description="Quadrotor plant simulator for one vehicle, connected to an autopilot over Zenoh "
        "(lockstep by default). 'python -m sim run SCENARIO' instead flies a scenario in one process "
        "(see 'python -m sim run --help'); 'python -m sim compare' runs controller campaigns and "
        "'python -m sim sitl' starts a fleet that waits for a ground station (each with --help). Exit status: "
        "0 flight completed, 1 mission not completed, 2 bad arguments or scenario, 3 autopilot lost or never seen, "
        "128+N stopped by signal N.",
    )
    p.add_argument("--scenario", default="paper", help="built-in scenario ('paper') or a TOML file (default paper)")
    p.add_argument("--vehicle-id", type=int, default=1, help="vehicle id = MAVLink sysid, 1-244 (default 1)")
    p.add_argument("--realtime", action="store_true", help="pace on the wall clock instead of lockstep")
    p.add_argument("--speed", type=float, help="speed factor: lockstep default is as fast as possible, real time 1")
    p.add_argument("--duration", type=float, help="override the scenario's duration, s")
    p.add_argument(
        "--spawn-autopilot",
        action="store_true",
        help="also start this vehicle's autopilot (--auto-start) and stop it at the end",
    )
    p.add_argument(
        "--autopilot-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="extra argument for the spawned autopilot (repeatable)",
    )
    p.add_argument("--lockstep-timeout", type=float, default=5.0, help="s without an answer before failing")
    p.add_argument("--startup-timeout", type=float, default=30.0, help="s to wait for the autopilot to appear")
    _common(p)
    transport.add_arguments(p)
    p.epilog = "Subcommand: run SCENARIO — fly in-process (python -m sim run --help)."
    return p


def summary_table(summary: dict) -> Table:
    t = Table(title=f"{summary['scenario']} — {summary['controller'].upper()}", show_header=False)
    t.add_column("quantity", style="bold")
    t.add_column("value")
    if summary.get("real_time_factor"):
        t.add_row(
            "simulated / wall time",
            f"{summary['sim_seconds']:.2f} s / {summary['wall_seconds']:.3f} s "
            f"({summary['real_time_factor']:.0f}× real time)",
        )
    for wp in summary.get("waypoints", []):
        at = wp["reached_at_s"]
        t.add_row(f"waypoint {wp['index']}", f"reached at {at:.2f} s" if at is not None else "[red]not reached")
    if "final_position" in summary:
        x, y, z = summary["final_position"]
        t.add_row("final position (ENU)", f"({x:.3f}, {y:.3f}, {z:.3f}) m")
        e, r = summary["attitude_error_deg"], summary["attitude_error_vs_raw_command_deg"]
        t.add_row("attitude error vs shaped command", f"rms {e['rms']:.3f}°, max {e['max']:.3f}°")
        t.add_row("attitude error vs raw command", f"rms {r['rms']:.3f}°, max {r['max']:.3f}°")
    if summary.get("ka_final") is not None:
        t.add_row(
            "Ka final",
            ", ".join(f"{k:.5f}" for k in summary["ka_final"])
            + (" (monotone)" if summary["ka_monotone"] else " [red](not monotone)"),
        )
    if "torque_total_variation" in summary:
        t.add_row("torque total variation", f"{summary['torque_total_variation']:.3f} N m/s")
        t.add_row("max tilt", f"{summary['max_tilt_deg']:.2f}°")
    link = summary.get("link")
    if link:
        t.add_row("link", f"{link['mode']}, {link['outcome']}, {link['steps']} steps")
        lat = link.get("sensor_to_actuator_ms")
        if lat:
            t.add_row("sensor → actuator", f"p50 {lat['p50']:.2f} ms, p99 {lat['p99']:.2f} ms, max {lat['max']:.2f} ms")
    return t


def _report(result, args: argparse.Namespace, console: Console) -> None:
    from sim import report

    if args.out:
        for path in report.write_report(result, args.out, figure=not args.no_figure):
            log.info("wrote %s", path)
    if args.json:
        print(json.dumps(result.summary, indent=2))
    else:
        console.print(summary_table(result.summary))
        if args.out:
            console.print(f"report written to [bold]{args.out}[/]")


def _flight_ok(summary: dict) -> bool:
    return bool(summary.get("all_waypoints_reached") and summary.get("rotor_commands_valid"))


def cmd_run(args: argparse.Namespace, console: Console) -> int:
    from sim import runner, scenario

    try:
        sc = runner.load(args.scenario)
    except scenario.ScenarioError as exc:
        console.print(f"[red]error:[/] {exc}")
        return ExitCode.USAGE
    if args.feedback:
        sc = replace(sc, feedback=args.feedback)
    try:
        sc = scenario.with_wind(sc, args.wind, args.turbulence)
    except ValueError as exc:
        console.print(f"[red]error:[/] {exc}")
        return ExitCode.USAGE
    result = runner.fly(sc, args.controller)
    _report(result, args, console)
    return ExitCode.OK if _flight_ok(result.summary) else ExitCode.MISSION_NOT_COMPLETED


def spawn_autopilot(args: argparse.Namespace, settings: transport.ZenohSettings) -> subprocess.Popen:
    # the simulator's own run reproduces its scenario as the paper flies it; --autopilot-arg --profile px4 changes it
    cmd = [
        sys.executable,
        "-m",
        "autopilot",
        "--vehicle-id",
        str(args.vehicle_id),
        "--scenario",
        args.scenario,
        "--auto-start",
        "--exit-on-sim-loss",
        "--profile",
        "paper",
    ]
    if args.zenoh_config:
        cmd += ["--zenoh-config", str(args.zenoh_config)]
    for ep in settings.listen:
        cmd += ["--connect", ep]
    if args.realtime:
        cmd.append("--realtime")
    if args.controller:
        cmd += ["--controller", args.controller]
    if args.feedback:
        cmd += ["--feedback", args.feedback]
    if args.verbose:
        cmd.append("-" + "v" * args.verbose)
    cmd += args.autopilot_arg
    log.info("spawning %s", " ".join(cmd))
    return subprocess.Popen(cmd, preexec_fn=die_with_parent if sys.platform == "linux" else None)


def cmd_plant(args: argparse.Namespace, console: Console) -> int:
    from autopilot.common.simlink.runtime import StopFlag
    from sim import failures, report, runner, scenario
    from sim.node import SimOptions, SimulatorNode

    try:
        keys.check_vehicle_id(args.vehicle_id)
        sc = runner.load(args.scenario)  # both halves, so a bad controller table fails here and not in the autopilot
        if args.duration:
            sc = replace(sc, duration=args.duration)
        if args.controller:
            sc = replace(sc, controller=args.controller)
        if args.feedback:
            sc = replace(sc, feedback=args.feedback)
        sc = scenario.with_wind(sc, args.wind, args.turbulence)
        if args.speed is not None and not args.speed > 0:
            raise ValueError("--speed must be positive")
    except (scenario.ScenarioError, ValueError) as exc:
        console.print(f"[red]error:[/] {exc}")
        return ExitCode.USAGE
    settings = transport.settings_from_args(args, default_listen=(transport.default_endpoint(args.vehicle_id),))
    opts = SimOptions(
        vehicle_id=args.vehicle_id,
        realtime=args.realtime,
        speed=args.speed,
        want_controller_state=True,
        startup_timeout=args.startup_timeout,
        lockstep_timeout=args.lockstep_timeout,
    )
    stop = StopFlag().install()
    node = SimulatorNode(sc, opts, settings)
    child = spawn_autopilot(args, settings) if args.spawn_autopilot else None
    try:
        code = node.run(stop)
    finally:
        if child is not None:
            rc = stop_process(child, 3.0)
            log.info("autopilot exited with status %s", rc)
    result = report.result(
        node.sim,
        sc.controller,
        node.wall_seconds,
        link=node.link_summary(),
        failures=failures.report(node.sim.failures.history),
    )
    _report(result, args, console)
    if code == ExitCode.OK and node.outcome == "completed":
        return ExitCode.OK if _flight_ok(result.summary) else ExitCode.MISSION_NOT_COMPLETED
    return code


# Commands with a module of their own: ``python -m sim NAME ...`` hands the rest of the line to ``module.main``.
SUBCOMMANDS = {
    "compare": "sim.campaign.cli",  # controller campaigns over seeds and variations
    "sitl": "sim.fleet",  # a PX4-style SITL fleet that waits for ground software
}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in SUBCOMMANDS:
        import importlib

        return int(importlib.import_module(SUBCOMMANDS[argv[0]]).main(argv[1:]))
    run_mode = bool(argv) and argv[0] == "run"
    args = build_run_parser().parse_args(argv[1:]) if run_mode else build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(asctime)s sim[%(process)d] %(levelname)s: %(message)s",
    )
    console = Console()
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    return cmd_run(args, console) if run_mode else cmd_plant(args, console)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

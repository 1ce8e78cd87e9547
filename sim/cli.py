"""``python -m sim``: the simulator's command line."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

EXIT_OK, EXIT_FLIGHT_FAILED, EXIT_USAGE = 0, 1, 2

log = logging.getLogger("sim")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sim", description="Quadrotor plant simulator and scenario runner.")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv for debug)")
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser(
        "run",
        help="fly a scenario in one process (plant + flight controller, no Zenoh, no MAVLink)",
        description="Fly a scenario in-process and write summary.json, log.npz and figure.png. "
        "Exit status: 0 all waypoints reached with valid rotor commands, 1 flight failed, 2 bad arguments or "
        "scenario.",
    )
    run.add_argument("scenario", help="built-in scenario name ('paper') or a TOML scenario file")
    run.add_argument("--controller", choices=("asmc", "pd"), help="attitude controller (default: the scenario's)")
    run.add_argument("--out", type=Path, help="directory for summary.json, log.npz and figure.png")
    run.add_argument("--no-figure", action="store_true", help="skip figure.png")
    run.add_argument("--json", action="store_true", help="print the summary as JSON instead of a table")
    return p


def _summary_table(summary: dict) -> Table:
    t = Table(title=f"{summary['scenario']} — {summary['controller'].upper()}", show_header=False)
    t.add_column("quantity", style="bold")
    t.add_column("value")
    t.add_row("simulated / wall time", f"{summary['sim_seconds']:.2f} s / {summary['wall_seconds']:.3f} s "
              f"({summary['real_time_factor']:.0f}× real time)")  # fmt: skip
    for wp in summary["waypoints"]:
        at = wp["reached_at_s"]
        t.add_row(f"waypoint {wp['index']}", f"reached at {at:.2f} s" if at is not None else "[red]not reached")
    x, y, z = summary["final_position"]
    t.add_row("final position (ENU)", f"({x:.3f}, {y:.3f}, {z:.3f}) m")
    e, r = summary["attitude_error_deg"], summary["attitude_error_vs_raw_command_deg"]
    t.add_row("attitude error vs shaped command", f"rms {e['rms']:.3f}°, max {e['max']:.3f}°")
    t.add_row("attitude error vs raw command", f"rms {r['rms']:.3f}°, max {r['max']:.3f}°")
    if summary["ka_final"] is not None:
        t.add_row("Ka final", ", ".join(f"{k:.5f}" for k in summary["ka_final"]) +
                  (" (monotone)" if summary["ka_monotone"] else " [red](not monotone)"))  # fmt: skip
    t.add_row("torque total variation", f"{summary['torque_total_variation']:.3f} N m/s")
    t.add_row("max tilt", f"{summary['max_tilt_deg']:.2f}°")
    return t


def cmd_run(args: argparse.Namespace, console: Console) -> int:
    from sim import runner, scenario

    try:
        sc = scenario.load(args.scenario)
    except scenario.ScenarioError as exc:
        console.print(f"[red]error:[/] {exc}")
        return EXIT_USAGE
    result = runner.fly(sc, args.controller)
    s = result.summary
    if args.out:
        for path in runner.write_report(result, args.out, figure=not args.no_figure):
            log.info("wrote %s", path)
    if args.json:
        import json

        print(json.dumps(s, indent=2))
    else:
        console.print(_summary_table(s))
        if args.out:
            console.print(f"report written to [bold]{args.out}[/]")
    ok = s["all_waypoints_reached"] and s["rotor_commands_valid"]
    return EXIT_OK if ok else EXIT_FLIGHT_FAILED


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(asctime)s %(name)s %(levelname)s: %(message)s")
    console = Console(stderr=False)
    if args.command == "run":
        return cmd_run(args, console)
    return EXIT_USAGE  # pragma: no cover - argparse requires a command


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

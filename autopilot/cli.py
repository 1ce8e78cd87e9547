"""``python -m autopilot``: the flight-controller process."""

from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import replace
from pathlib import Path

from autopilot import config
from autopilot.common import scenario_file
from autopilot.common.exitcodes import ExitCode
from autopilot.common.scenario_file import CONTROLLERS, DEFAULT_PROFILE, FEEDBACK, PROFILES
from autopilot.common.simlink import keys, transport
from autopilot.common.simlink.runtime import StopFlag
from autopilot.control.guidance import enu_to_ned_waypoint
from autopilot.flight_controller import FlightController
from autopilot.mavlink.link import Endpoint, default_endpoints, parse_signing_key
from autopilot.node import AutopilotNode, NodeOptions

log = logging.getLogger("autopilot")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m autopilot",
        description="Flight controller (ASMC attitude loop at 100 Hz) connected to the simulator over Zenoh. "
        "Exit status: 0 stopped normally, 2 bad arguments, 3 simulator lost (with --exit-on-sim-loss), "
        "128+N stopped by signal N.",
    )
    p.add_argument("--vehicle-id", type=int, default=1, help="vehicle id = MAVLink sysid, 1-244 (default 1)")
    p.add_argument(
        "--scenario",
        default="paper",
        help="scenario with the controller settings: 'paper' or a TOML file (default paper)",
    )
    p.add_argument(
        "--profile",
        choices=PROFILES,
        default=DEFAULT_PROFILE,
        help="px4: PX4 SITL's flight envelope and defaults, flight-stack ASMC, estimated feedback; "
        "paper: the scenario as the paper flies it (default %(default)s)",
    )
    p.add_argument(
        "--mission",
        help="local mission file of 'x, y, z, heading' ENU rows, or 'paper' (default: the scenario's waypoints)",
    )
    p.add_argument("--auto-start", action="store_true", help="arm and fly the mission at the first sensor data")
    p.add_argument("--controller", choices=CONTROLLERS, help="attitude controller (default: the scenario's)")
    p.add_argument("--feedback", choices=FEEDBACK, help="state feedback source (default truth)")
    p.add_argument("--realtime", action="store_true", help="run the control loop on the wall clock (not lockstep)")
    p.add_argument(
        "--gcs-loss-failsafe",
        action="store_true",
        help="with --auto-start, keep the GCS-loss failsafe on (off in headless runs)",
    )
    p.add_argument("--exit-on-sim-loss", action="store_true", help="exit (status 3) when the simulator disappears")
    p.add_argument(
        "--mavlink",
        action="append",
        default=[],
        metavar="[gcs=|api=]URL",
        help="MAVLink endpoint (repeatable), e.g. api=udpout:127.0.0.1:14540; default: PX4 SITL's "
        "udpout 14550 (gcs) and 14540 + id - 1 (api)",
    )
    p.add_argument("--no-mavlink", action="store_true", help="no MAVLink interface at all")
    p.add_argument(
        "--signing-key",
        metavar="HEX",
        help="MAVLink 2 signing key (64 hex digits): sign everything, ignore unsigned commands",
    )
    p.add_argument(
        "--params",
        type=Path,
        metavar="FILE",
        help="keep parameters in this JSON file across restarts (default: not kept)",
    )
    p.add_argument(
        "--storage",
        type=Path,
        metavar="DIR",
        help="the vehicle's storage (PX4 SITL's rootfs): ULog files in DIR/log (SDLOG_MODE), served "
        "with DIR over MAVLink FTP and log download (default: no logs, no FTP)",
    )
    p.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv for debug)")
    transport.add_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(asctime)s autopilot[%(process)d] %(levelname)s: %(message)s",
    )
    try:
        keys.check_vehicle_id(args.vehicle_id)
        table = scenario_file.load_scenario_table(args.scenario)
        fc_config, rows = config.flight_controller_config(table)
        fc_config = config.apply_profile(fc_config, table, args.profile)
        if args.mission:
            rows = scenario_file.load_rows(args.mission)
        if args.controller:
            fc_config = replace(fc_config, controller=args.controller)
        if args.feedback:
            fc_config = replace(fc_config, feedback=args.feedback)
        signing_key = parse_signing_key(args.signing_key) if args.signing_key else None
        endpoints = (
            ()
            if args.no_mavlink
            else tuple(Endpoint.parse(e) for e in args.mavlink) or tuple(default_endpoints(args.vehicle_id))
        )
    except (scenario_file.ConfigError, ValueError, KeyError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return ExitCode.USAGE
    if args.auto_start and not args.gcs_loss_failsafe:
        # docs/conventions.md, Clocks: in a headless auto-start run GCS-loss supervision is off unless asked for
        fc_config = replace(fc_config, failsafe=replace(fc_config.failsafe, gcs_loss_action=0))
    fc = FlightController(fc_config, [enu_to_ned_waypoint(*r) for r in rows], auto_start=args.auto_start)
    settings = transport.settings_from_args(args, default_connect=(transport.default_endpoint(args.vehicle_id),))
    opts = NodeOptions(
        vehicle_id=args.vehicle_id,
        realtime=args.realtime,
        exit_on_sim_loss=args.exit_on_sim_loss,
        mavlink=endpoints,
        params_file=args.params,
        signing_key=signing_key,
        storage=args.storage,
    )
    stop = StopFlag().install()
    return AutopilotNode(fc, opts, settings).run(stop)

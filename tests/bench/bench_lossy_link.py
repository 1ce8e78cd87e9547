"""Benchmark (not a test): MAVSDK 4.1 mission upload + download through a lossy UDP link, first-try success.

    python tests/bench/bench_lossy_link.py [--runs 50] [--loss 0.2] [--items 20] [--speed 2] [--seed 0]

For each vehicle setting, one SITL stack (lockstep at ``--speed``) and one MAVSDK (its native core) behind a proxy
that drops each datagram with probability ``--loss`` in both directions (tests/support/lossy_proxy.py); then
``--runs`` runs, each reseeding the proxy (seed, seed + 1, …) and calling upload_mission and download_mission once
each with a fresh ``--items``-waypoint plan. A run succeeds first try when both calls succeed and the download is
the plan. After a failed run the next waits until the vehicle has abandoned that transfer (ABORT_S), so that one
failure does not cause the next. The settings: "no-repeats" (the vehicle's repeated answers off, MIS_ACK_RPT 0)
and "default" (the vehicle as shipped; docs/px4-compatibility.md §2.6). Target for the default ≥ 95 %. Prints the
figures with the reasons of the failures, how many runs lost the upload's first final ACK, and the machine.
Figures: docs/benchmarks.md §4.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.mission.mission import MissionAsync  # noqa: E402
from mavsdk.logging import LogLevel, log_subscribe  # noqa: E402
from mavsdk.plugins.mission import MissionError, MissionPlan  # noqa: E402

from autopilot.common.mavlink_dialect import common as m  # noqa: E402
from autopilot.flight_controller import FlightControllerConfig  # noqa: E402
from autopilot.mavlink.mission_service import ABORT_S  # noqa: E402
from sim.stack import SitlStack  # noqa: E402
from tests.bench.bench_inprocess import machine  # noqa: E402
from tests.support.lossy_proxy import TO_CLIENT, LossyProxy  # noqa: E402
from tests.support.mavsdk_missions import grid_plan, same_mission  # noqa: E402

SETTLE_S = 1.0  # between runs: any ACK repeats of the run before have ended (3 × 0.15 s)
AFTER_FAILURE_S = ABORT_S + 0.5  # after a failed run: the vehicle has abandoned that upload, so runs are independent
CALL_TIMEOUT_S = 60.0  # a call that hangs counts as failed; MAVSDK's own give up after a few seconds
WARNINGS: Counter[str] = Counter()


def _quiet(level: LogLevel, message: str, file: str | None, line: int) -> bool:
    if level >= LogLevel.WARN:
        WARNINGS[message] += 1
    return True  # MAVSDK prints nothing itself: the figures stay readable


def plan(items: int, run: int) -> MissionPlan:
    """A plan of its own for each run (altitudes differ), so the download must be this run's upload."""
    return grid_plan(items, 0.01 * run)


@dataclass
class Outcome:
    name: str
    repeats: int
    ok: list[bool] = field(default_factory=list)
    failures: Counter[str] = field(default_factory=Counter)
    seconds: list[float] = field(default_factory=list)
    first_ack_lost: int = 0  # runs whose upload's first MISSION_ACK(ACCEPTED) to the client was dropped
    first_ack_lost_ok: int = 0  # … and that still succeeded
    datagrams: Counter[str] = field(default_factory=Counter)
    dropped: Counter[str] = field(default_factory=Counter)
    setup_s: float = 0.0


async def _call(what: str, coro):
    try:
        return await asyncio.wait_for(coro, CALL_TIMEOUT_S), None
    except MissionError as exc:
        return None, f"{what} {exc.result.name}"
    except TimeoutError:
        return None, f"{what} hung > {CALL_TIMEOUT_S:.0f} s"


async def _session(proxy: LossyProxy, out: Outcome, runs: int, items: int, seed: int) -> None:
    proxy.reseed(seed - 1)  # discovery goes through the same loss
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(proxy.client_url_mavsdk)
        system = await sdk.first_autopilot(timeout_s=60.0)
        if system is None:
            raise RuntimeError("MAVSDK found no autopilot through the proxy")
        mission = MissionAsync(system)
        for run in range(runs):
            await asyncio.sleep(SETTLE_S if all(out.ok[-1:]) else AFTER_FAILURE_S)
            proxy.reseed(seed + run)
            mark = len(proxy.watched)
            mission_plan = plan(items, run)
            t0 = time.monotonic()
            _, why = await _call("upload", mission.upload_mission(mission_plan))
            down = None
            if why is None:
                down, why = await _call("download", mission.download_mission())
            if why is None and not same_mission(mission_plan, down):
                why = "download differs from the upload"
            out.seconds.append(time.monotonic() - t0)
            out.ok.append(why is None)
            if why is not None:
                out.failures[why] += 1
            acks = [
                fwd for d, msg, fwd in proxy.watched[mark:] if d == TO_CLIENT and msg.type == m.MAV_MISSION_ACCEPTED
            ]
            if acks and not acks[0]:
                out.first_ack_lost += 1
                out.first_ack_lost_ok += why is None


def _ack_repeats(tmp: Path, repeats: int) -> tuple[str, ...]:
    """The autopilot's arguments for MIS_ACK_RPT = ``repeats`` (a parameter file)."""
    path = tmp / "params.json"
    path.write_text(json.dumps({"MIS_ACK_RPT": repeats}))
    return ("--params", str(path))


def measure(name: str, repeats: int, args: argparse.Namespace) -> Outcome:
    out = Outcome(name, repeats)
    t0 = time.monotonic()
    with (
        tempfile.TemporaryDirectory() as tmp,
        SitlStack(speed=args.speed, figure=False, autopilot_args=_ack_repeats(Path(tmp), repeats)) as stack,
    ):
        with LossyProxy(stack.vehicles[0].api_port, loss=args.loss, watch=("MISSION_ACK",)) as proxy:
            out.setup_s = time.monotonic() - t0
            asyncio.run(_session(proxy, out, args.runs, args.items, args.seed))
        out.datagrams, out.dropped = proxy.forwarded + proxy.dropped, proxy.dropped
    return out


def report(o: Outcome) -> None:
    n, ok = len(o.ok), sum(o.ok)
    s = sorted(o.seconds)
    print(
        f"{o.name:6s} (final-ACK repeats {o.repeats}): first-try success {ok}/{n} = {100 * ok / n:.1f} %; "
        f"upload+download p50 {statistics.median(s):.2f} s, max {s[-1]:.2f} s"
    )
    print(f"        first final ACK lost in {o.first_ack_lost} runs, {o.first_ack_lost_ok} of them still succeeded")
    lost = {
        d: f"{o.dropped[d]}/{o.datagrams[d]} ({100 * o.dropped[d] / max(1, o.datagrams[d]):.1f} %)"
        for d in sorted(o.datagrams)
    }
    print(f"        datagrams dropped: {lost}; stack + MAVSDK start {o.setup_s:.1f} s")
    for why, count in o.failures.most_common():
        print(f"        failed: {why} × {count}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=50, help="runs per setting (default 50)")
    ap.add_argument("--loss", type=float, default=0.2, help="drop probability per datagram, each way (default 0.2)")
    ap.add_argument("--items", type=int, default=20, help="waypoints per mission (default 20)")
    ap.add_argument("--speed", type=float, default=2.0, help="lockstep speed of the stack (default 2)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the first run (default 0)")
    ap.add_argument("--only", choices=("no-repeats", "default"), help="measure one setting only")
    args = ap.parse_args()
    log_subscribe(_quiet)
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs; {machine()}")
    print(
        f"MAVSDK mission upload + download of {args.items} items through {100 * args.loss:.0f} % loss each way, "
        f"{args.runs} seeded runs per setting (seeds {args.seed}…{args.seed + args.runs - 1}), lockstep at "
        f"{args.speed:g}×; target (default) ≥ 95 %"
    )
    t0 = time.monotonic()
    settings = [("no-repeats", 0), ("default", FlightControllerConfig().mission_ack_repeats)]
    for name, repeats in settings:
        if args.only in (None, name):
            report(measure(name, repeats, args))
    if WARNINGS:
        top = "; ".join(f"{msg!r} × {k}" for msg, k in WARNINGS.most_common(5))
        print(f"MAVSDK warnings (most common): {top}")
    print(f"total {time.monotonic() - t0:.0f} s; machine load now: {machine().rsplit(', ', 1)[1]}")


if __name__ == "__main__":
    main()

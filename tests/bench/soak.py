"""Soak (not a test): one real-time vehicle flown by MAVSDK, mission after mission, for hours.

    python tests/bench/soak.py [--minutes 120] [--report-minutes 60] [--json FILE]

Starts one simulator and one autopilot in real time (SitlStack, as ``python -m sim sitl --realtime``), then flies
back to back: arm, take off, a 6-item mission (a 20 m square at 5 m/s), RTL (RTL_RETURN_ALT set to the mission's 5
m), landing and auto-disarm, with MAVSDK on the API link. Meanwhile it samples, about every 10 s, the autopilot's
loop statistics from its Zenoh status key (deadline misses and the control period's error over the newest 30 s,
autopilot/node.py) and the resident memory (VmRSS) of both processes. Every ``--report-minutes`` it prints that
period's figures: missions completed and failed, deadline misses as a share of loop periods, the period error p99
(the largest and the median of the 30 s windows' p99), the sensor-to-actuator latency p99, each process's resident
memory and its growth since the first report, and whether either process was restarted or died. The last line is the
whole run's verdict against the soak's goals: every mission completed, misses < 0.1 %, memory growth < 5 MB, no
restart.

Resident memory is measured from the end of the first mission, so the first allocations (MAVSDK's first
connection, the statistics windows' one-time allocation) count as start-up, not growth.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import zenoh  # noqa: E402
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission.mission import MissionAsync  # noqa: E402
from mavsdk.asyncio.plugins.param.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.mission import MissionItem, MissionPlan  # noqa: E402

from autopilot.common.simlink import keys  # noqa: E402
from sim.campaign.output import machine  # noqa: E402
from sim.stack import SitlStack  # noqa: E402
from tests.support.aio import first  # noqa: E402
from tests.support.geo import near_home  # noqa: E402

GOAL_MISSES_PCT, GOAL_GROWTH_MB = 0.1, 5.0
SQUARE = ((0, 0), (20, 0), (20, 20), (0, 20), (0, 0), (10, 10))  # north, east m: six items
ALTITUDE, SPEED = 5.0, 5.0  # m above home, m/s
MISSION_TIMEOUT = 240.0  # s wall for one whole mission, take-off to disarm


def plan() -> MissionPlan:
    items = []
    for n, e in SQUARE:
        lat, lon = near_home(n, e)
        items.append(
            MissionItem(
                latitude_deg=lat,
                longitude_deg=lon,
                relative_altitude_m=ALTITUDE,
                speed_m_s=SPEED,
                is_fly_through=True,
                acceptance_radius_m=1.0,
            )
        )
    return MissionPlan(items)


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


@dataclass
class Period:
    """What one reporting period saw."""

    start: float
    missions_ok: int = 0
    missions_failed: list[str] = field(default_factory=list)
    mission_seconds: list[float] = field(default_factory=list)
    err_p99: list[float] = field(default_factory=list)  # ms, one per 30 s status window sampled
    lat_p99: list[float] = field(default_factory=list)
    first_loop: dict[str, int] | None = None
    last_loop: dict[str, int] | None = None


class StatusWatch:
    """The newest autopilot status, from its Zenoh key (the probe is a peer of the simulator's endpoint)."""

    def __init__(self, stack: SitlStack) -> None:
        c = zenoh.Config()
        c.insert_json5("mode", '"peer"')
        c.insert_json5("listen/endpoints", "[]")
        c.insert_json5("scouting/multicast/enabled", "false")
        c.insert_json5("connect/endpoints", json.dumps([stack.vehicles[0].zenoh_endpoint]))
        self.session = zenoh.open(c)
        self.lock = threading.Lock()
        self.latest: dict[str, Any] | None = None
        vid = stack.vehicles[0].vehicle_id
        self.sub = self.session.declare_subscriber(keys.key(vid, keys.STATUS_AUTOPILOT), self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        s = json.loads(sample.payload.to_bytes())
        with self.lock:
            self.latest = s

    def loop(self) -> dict[str, Any] | None:
        with self.lock:
            return self.latest["loop"] if self.latest and self.latest.get("loop") else None

    def close(self) -> None:
        self.sub.undeclare()
        self.session.close()


async def fly_one(action: ActionAsync, mission: MissionAsync, telemetry: TelemetryAsync) -> None:
    await first(telemetry.subscribe_health(), lambda h: h.is_armable and h.is_global_position_ok, 60)
    await mission.upload_mission(plan())
    await action.arm()
    await action.takeoff()
    await first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 2.0, 60)
    await mission.start_mission()
    n = len(SQUARE)
    await first(mission.subscribe_mission_progress(), lambda p: p.total == n and p.current == n, 150)
    await action.return_to_launch()
    await first(telemetry.subscribe_in_air(), lambda air: not air, 120)
    await first(telemetry.subscribe_armed(), lambda armed: not armed, 30)


def loop_counts(loop: dict[str, Any] | None) -> dict[str, int] | None:
    if loop is None or loop.get("period_ms") is None:
        return None
    total = loop["period_ms"].get("n_total", loop["period_ms"]["n"])
    return {"periods": int(total), "misses": int(loop["deadline_misses"])}


def report(i: int, p: Period, mem: dict[str, float], mem0: dict[str, float] | None, alive: bool) -> dict[str, Any]:
    a, b = p.first_loop, p.last_loop
    periods = (b["periods"] - a["periods"]) if a and b else 0
    misses = (b["misses"] - a["misses"]) if a and b else 0
    row = {
        "period": i,
        "minutes": round((time.monotonic() - p.start) / 60, 1),
        "missions_completed": p.missions_ok,
        "missions_failed": len(p.missions_failed),
        "failures": p.missions_failed[:5],
        "mission_s_median": round(statistics.median(p.mission_seconds), 1) if p.mission_seconds else None,
        "loop_periods": periods,
        "deadline_misses": misses,
        "misses_pct": 100 * misses / periods if periods else None,
        "period_err_p99_ms_max": max(p.err_p99) if p.err_p99 else None,
        "period_err_p99_ms_median": statistics.median(p.err_p99) if p.err_p99 else None,
        "latency_p99_ms_max": max(p.lat_p99) if p.lat_p99 else None,
        "rss_mb": {k: round(v, 1) for k, v in mem.items()},
        "rss_growth_mb": {k: round(v - mem0[k], 2) for k, v in mem.items()} if mem0 else None,
        "processes_alive_unrestarted": alive,
    }
    pct = f"{row['misses_pct']:.3f} %" if row["misses_pct"] is not None else "n/a"
    err = row["period_err_p99_ms_max"]
    print(
        f"[{row['minutes']:6.1f} min] period {i}: missions {p.missions_ok} completed, {len(p.missions_failed)} "
        f"failed (median {row['mission_s_median']} s); deadline misses {misses}/{periods} = {pct}; period error "
        f"p99 max {err if err is None else round(err, 3)} ms (median "
        f"{row['period_err_p99_ms_median'] and round(row['period_err_p99_ms_median'], 3)} ms); latency p99 max "
        f"{row['latency_p99_ms_max'] and round(row['latency_p99_ms_max'], 3)} ms; RSS {row['rss_mb']} MB, growth "
        f"{row['rss_growth_mb']} MB; processes alive, not restarted: {alive}",
        flush=True,
    )
    return row


async def soak(stack: SitlStack, minutes: float, report_minutes: float) -> list[dict[str, Any]]:
    watch = StatusWatch(stack)
    procs = stack.processes
    pids = {name: p.pid for name, p in procs.items()}
    rows: list[dict[str, Any]] = []
    mem0: dict[str, float] | None = None
    end = time.monotonic() + 60 * minutes
    p = Period(time.monotonic())
    next_report = p.start + 60 * report_minutes

    def alive() -> bool:
        return all(pr.poll() is None and pr.pid == pids[n] for n, pr in stack.processes.items())

    async def sampler() -> None:
        while True:
            loop = watch.loop()
            counts = loop_counts(loop)
            if counts is not None:
                if p.first_loop is None:
                    p.first_loop = counts
                p.last_loop = counts
                if loop and loop.get("period_error_ms"):
                    p.err_p99.append(loop["period_error_ms"]["p99"])
                if loop and loop.get("sensor_to_actuator_latency_ms"):
                    p.lat_p99.append(loop["sensor_to_actuator_latency_ms"]["p99"])
            await asyncio.sleep(10.0)

    try:
        async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
            await sdk.add_any_connection(stack.vehicles[0].mavsdk_url)
            system = await sdk.first_autopilot(timeout_s=60.0)
            assert system is not None, "no autopilot on the API link"
            action, mission, telemetry = ActionAsync(system), MissionAsync(system), TelemetryAsync(system)
            # RTL at the mission's altitude: no climb first, so a mission takes about a minute
            await ParamAsync(system).set_param_float("RTL_RETURN_ALT", ALTITUDE)
            task = asyncio.create_task(sampler())
            while time.monotonic() < end:
                t0 = time.monotonic()
                try:
                    await asyncio.wait_for(fly_one(action, mission, telemetry), MISSION_TIMEOUT)
                    p.missions_ok += 1
                    p.mission_seconds.append(time.monotonic() - t0)
                except Exception as exc:  # a failed mission is a figure, the soak goes on
                    p.missions_failed.append(f"{type(exc).__name__}: {exc}"[:200])
                    if not alive():
                        break
                if mem0 is None:
                    mem0 = {n: rss_mb(pid) for n, pid in pids.items()}
                if time.monotonic() >= next_report or time.monotonic() >= end:
                    await asyncio.sleep(11.0)  # one more status sample after the period's last mission
                    mem = {n: rss_mb(pid) for n, pid in pids.items()}
                    rows.append(report(len(rows) + 1, p, mem, mem0, alive()))
                    last = p.last_loop
                    p = Period(time.monotonic(), first_loop=last)
                    next_report = p.start + 60 * report_minutes
            task.cancel()
            if p.missions_ok or p.missions_failed:
                mem = {n: rss_mb(pid) for n, pid in pids.items() if Path(f"/proc/{pid}").exists()}
                rows.append(report(len(rows) + 1, p, mem, mem0, alive()))
    finally:
        watch.close()
    return rows


def verdict(rows: list[dict[str, Any]]) -> dict[str, Any]:
    ok = sum(r["missions_completed"] for r in rows)
    failed = sum(r["missions_failed"] for r in rows)
    periods = sum(r["loop_periods"] for r in rows)
    misses = sum(r["deadline_misses"] for r in rows)
    growth = rows[-1]["rss_growth_mb"] if rows and rows[-1]["rss_growth_mb"] else {}
    alive = all(r["processes_alive_unrestarted"] for r in rows)
    pct = 100 * misses / periods if periods else float("nan")
    holds = (
        failed == 0 and ok > 0 and pct < GOAL_MISSES_PCT and alive and all(g < GOAL_GROWTH_MB for g in growth.values())
    )
    return {
        "missions_completed": ok,
        "missions_failed": failed,
        "misses_pct": pct,
        "rss_growth_mb": growth,
        "alive": alive,
        "holds": holds,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=120.0, help="how long to fly missions (default 120)")
    ap.add_argument("--report-minutes", type=float, default=60.0, help="a report every so many minutes (60)")
    ap.add_argument("--json", type=Path, help="also write the reports and the verdict to this file")
    args = ap.parse_args(argv)
    print(f"machine: {machine()}", flush=True)
    with SitlStack(realtime=True, speed=None, duration=None, figure=False, healthy_timeout=120.0) as stack:
        rows = asyncio.run(soak(stack, args.minutes, args.report_minutes))
        codes = stack.close()
    v = verdict(rows)
    print(
        f"soak: {v['missions_completed']} missions completed, {v['missions_failed']} failed; deadline misses "
        f"{v['misses_pct']:.3f} % (goal < {GOAL_MISSES_PCT} %); RSS growth {v['rss_growth_mb']} MB (goal < "
        f"{GOAL_GROWTH_MB} MB); no restart: {v['alive']}; exit codes {codes}: "
        f"{'holds' if v['holds'] else 'does not hold'}"
    )
    print(f"machine after: {machine()}", flush=True)
    if args.json:
        args.json.write_text(json.dumps({"reports": rows, "verdict": v, "exit_codes": codes}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

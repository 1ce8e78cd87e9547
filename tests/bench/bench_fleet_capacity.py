"""Benchmark (not a test): how many real-time vehicles this machine holds.

    python tests/bench/bench_fleet_capacity.py [--vehicles 10] [--seconds 30] [--settle 5] [--sweep 6,8,10]
                                               [--normal-scheduler]

Starts a fleet as ``python -m sim sitl --realtime`` does (SitlStack: one simulator and one autopilot per vehicle,
each autopilot streaming its default ground-station and API telemetry to its own UDP ports), waits until every
vehicle is healthy and ``--settle`` more seconds, then for ``--seconds`` reads every autopilot's loop statistics
from its Zenoh status key (the status's percentiles cover its newest 30 s, autopilot/node.py) and the CPU time of
every process from /proc. Prints per vehicle: deadline misses in the window (share of its loop periods), the share
of periods that found no fresh sensor sample (stale), the control period's error p50/p99/max, the
sensor-to-actuator latency p99 (a sample's age when the controller acts on it), CPU per process and the loop's
scheduler (SCHED_FIFO where the process may, as PX4's posix tasks, with Zenoh's link threads just below;
``--normal-scheduler`` keeps the normal one); then the worst vehicle against the goal (misses < 1 %, period error
p99 < 2 ms, latency p99 < 2 ms) and the machine (cores, load) before and after.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import zenoh  # noqa: E402

from autopilot.common.simlink import keys  # noqa: E402
from autopilot.common.simlink.runtime import RT_PRIORITY_ENV  # noqa: E402
from sim.campaign.output import machine  # noqa: E402
from sim.stack import SitlStack  # noqa: E402

GOAL_MISSES, GOAL_P99_MS, GOAL_LATENCY_MS = 1.0, 2.0, 2.0  # %, ms, ms
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process, all its threads."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


@dataclass
class Window:
    steps: int
    misses: int
    stale: int
    loop: dict[str, Any]
    scheduler: str | None


def window(s: dict[str, Any]) -> Window:
    loop = s["loop"]
    return Window(s["steps"], loop["deadline_misses"], loop["stale_inputs"], loop, s.get("scheduler"))


def probe(endpoints: list[str]) -> zenoh.Session:
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')  # a client would talk to one of the simulators only
    c.insert_json5("listen/endpoints", "[]")
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("connect/endpoints", json.dumps(sorted(set(endpoints))))
    return zenoh.open(c)


def measure(n: int, seconds: float, settle: float) -> dict[str, Any]:
    with SitlStack(vehicles_count=n, realtime=True, speed=None, duration=None, figure=False) as stack:
        latest: dict[int, dict[str, Any]] = {}
        lock = threading.Lock()

        def on_status(sample: zenoh.Sample) -> None:
            s = json.loads(sample.payload.to_bytes())
            with lock:
                latest[s["vehicle_id"]] = s

        session = probe([v.zenoh_endpoint for v in stack.vehicles])
        try:
            subs = [
                session.declare_subscriber(keys.key(v.vehicle_id, keys.STATUS_AUTOPILOT), on_status)
                for v in stack.vehicles
            ]
            time.sleep(settle)
            procs = stack.processes
            cpu0 = {name: cpu_seconds(p.pid) for name, p in procs.items()}
            with lock:
                first = {vid: window(s) for vid, s in latest.items()}
            t0 = time.monotonic()
            time.sleep(seconds)
            with lock:
                last = {vid: window(s) for vid, s in latest.items()}
            wall = time.monotonic() - t0
            cpu = {name: (cpu_seconds(p.pid) - cpu0[name]) / wall for name, p in procs.items()}
            for sub in subs:
                sub.undeclare()
        finally:
            session.close()
        stack.check_alive()
    rows = []
    for v in sorted(last):
        a, b = first.get(v), last[v]
        if a is None:
            continue
        steps = max(1, b.steps - a.steps)
        ticks = steps + b.stale - a.stale  # loop periods: with a fresh sample (a step) or without one
        err, lat = b.loop["period_error_ms"], b.loop["sensor_to_actuator_latency_ms"]
        rows.append(
            {
                "vehicle": v,
                "steps": steps,
                "misses_pct": 100 * (b.misses - a.misses) / ticks,
                "stale_pct": 100 * (b.stale - a.stale) / ticks,
                "scheduler": b.scheduler,
                "err_p50": err["p50"],
                "err_p99": err["p99"],
                "err_max": err["max"],
                "lat_p99": lat["p99"] if lat else math.nan,
                "cpu_sim": cpu.get(f"sim-{v}", math.nan),
                "cpu_ap": cpu.get(f"autopilot-{v}", math.nan),
            }
        )
    return {"vehicles": n, "rows": rows, "cpu_total": sum(cpu.values()), "seen": len(rows)}


def report(r: dict[str, Any]) -> None:
    print(f"\n{r['vehicles']} vehicles, real time ({r['seen']} reported)")
    print(
        " id   steps  misses %  stale %  period err p50/p99/max ms  latency p99 ms  CPU sim  CPU autopilot  scheduler"
    )
    for x in r["rows"]:
        print(
            f"{x['vehicle']:3d} {x['steps']:7d} {x['misses_pct']:9.2f} {x['stale_pct']:8.1f}  {x['err_p50']:6.2f} "
            f"{x['err_p99']:6.2f} {x['err_max']:7.2f}        {x['lat_p99']:8.2f}      {100 * x['cpu_sim']:5.1f} %  "
            f"{100 * x['cpu_ap']:5.1f} %        {x['scheduler']}"
        )
    if not r["rows"]:
        print("no vehicle reported")
        return
    worst_miss = max(x["misses_pct"] for x in r["rows"])
    worst_p99 = max(x["err_p99"] for x in r["rows"])
    worst_lat = max(x["lat_p99"] for x in r["rows"])
    ok = (
        worst_miss < GOAL_MISSES
        and worst_p99 < GOAL_P99_MS
        and worst_lat < GOAL_LATENCY_MS
        and r["seen"] == r["vehicles"]
    )
    print(
        f"worst: misses {worst_miss:.2f} % (goal < {GOAL_MISSES:g} %), period error p99 {worst_p99:.2f} ms "
        f"(goal < {GOAL_P99_MS:g} ms), sensor-to-actuator latency p99 {worst_lat:.2f} ms (goal < "
        f"{GOAL_LATENCY_MS:g} ms): {'holds' if ok else 'does not hold'}; CPU all processes "
        f"{100 * r['cpu_total']:.0f} % of one core"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicles", type=int, default=10, help="fleet size (default 10)")
    ap.add_argument("--sweep", help="comma-separated fleet sizes instead of --vehicles, e.g. 6,8,10")
    ap.add_argument("--seconds", type=float, default=30.0, help="measurement window, s (default 30)")
    ap.add_argument("--settle", type=float, default=5.0, help="s after all are healthy before measuring (default 5)")
    ap.add_argument(
        "--normal-scheduler",
        action="store_true",
        help=f"keep every loop on the normal scheduler ({RT_PRIORITY_ENV}=0), for comparison",
    )
    args = ap.parse_args()
    if args.normal_scheduler:
        os.environ[RT_PRIORITY_ENV] = "0"  # inherited by every process of the stack
    sizes = [int(x) for x in args.sweep.split(",")] if args.sweep else [args.vehicles]
    print(f"machine: {machine()}")
    for n in sizes:
        report(measure(n, args.seconds, args.settle))
    print(f"\nmachine after: {machine()}")


if __name__ == "__main__":
    main()

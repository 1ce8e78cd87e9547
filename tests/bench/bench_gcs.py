"""Benchmark (not a test): the ground station against the whole stack.

    python tests/bench/bench_gcs.py

Prints the time from nothing to a healthy stack (1 and 3 vehicles), the wall time of ``gcs fly paper --sitl`` at
several lockstep speeds with its outcome and the waypoint times after the start, and the CPU that
``gcs monitor`` uses, with the machine and its load.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from sim.stack import SitlStack  # noqa: E402
from tests.bench.bench_inprocess import machine  # noqa: E402


def gcs(*args: str) -> tuple[subprocess.CompletedProcess, float, float]:
    """Run ``python -m gcs``; its result, wall seconds and CPU seconds (the gcs process alone)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "gcs", *args], cwd=ROOT, capture_output=True, text=True, timeout=600)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r, wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    print(f"machine: {machine()}")
    for n in (1, 3):
        t0 = time.monotonic()
        with SitlStack(vehicles_count=n, speed=1):
            healthy = time.monotonic() - t0
        print(f"stack of {n} vehicle(s): healthy after {healthy:.2f} s")
    for speed in ("1", "4", "10"):
        r, wall, _ = gcs("--json", "fly", "paper", "--sitl", "--speed", speed)
        out = json.loads(r.stdout)
        times = ", ".join(f"{x['after_start_s']:.2f}" for x in out.get("reached", []))
        print(
            f"fly paper --sitl --speed {speed}: exit {r.returncode}, {wall:.1f} s wall in all "
            f"({out.get('wall_seconds', 0):.1f} s flying), items at {times} s after the start"
        )
    with SitlStack(speed=1) as stack:
        r, wall, cpu = gcs("--url", stack.vehicles[0].gcs_url, "--json", "monitor", "--duration", "20")
        snap = json.loads(r.stdout.strip().splitlines()[-1])
        rate = sum(snap["link"]["rates"].values())
    print(
        f"monitor for 20 s: {cpu / wall * 100:.1f} % of one core at {rate:.0f} messages/s "
        f"(incl. start-up; load {os.getloadavg()[0]:.2f})"
    )


if __name__ == "__main__":
    main()

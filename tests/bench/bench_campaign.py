"""Benchmark (not a test): wall time of a campaign of 100 paper flights (30 s each) on all cores.

    python tests/bench/bench_campaign.py [--seeds 20] [--workers N] [--out DIR] [--process-per-flight]

Five configurations (pure law, boundary layer ε = 0.01 and 0.05, dead zone, PD) × 20 seeds of the paper scenario,
each flight from fresh state on a pool of worker processes (``--process-per-flight``: a process each), through the
same code as ``python -m sim compare`` (tables and figures included when --out is given). Prints the machine, the
wall time, the flights' own time summed (what one core would need) and the speed-up. Target: under 60 s on the
2-core machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from sim.campaign.output import machine
from sim.campaign.run import default_workers, run_campaign
from sim.campaign.spec import CampaignSpec, expand_variations, parse_config, seed_list

CONFIGS = ("pure", "bl:0.01", "bl:0.05", "dz:0.01", "pd")
TARGET_S = 60.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20, help="seeds per configuration (default 20: 100 flights)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: every core)")
    p.add_argument("--out", type=Path, help="also write campaign.json, campaign.md and the figures here")
    p.add_argument("--process-per-flight", action="store_true", help="a new worker process for every flight")
    a = p.parse_args()
    spec = CampaignSpec(
        "paper", tuple(parse_config(c) for c in CONFIGS), expand_variations(["nominal"]), seed_list(a.seeds)
    )
    print(f"machine: {platform.platform()}; {machine()}; {default_workers()} CPUs usable")
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    r = run_campaign(spec, a.workers, a.out, progress=sys.stderr.isatty(), process_per_flight=a.process_per_flight)
    wall = time.perf_counter() - t0
    c = r.doc["campaign"]
    n, flights = c["flights"], c["flight_seconds"]
    print(f"load average (1 min) before {load0:.2f}, after {os.getloadavg()[0]:.2f}")
    mode = "a process per flight" if a.process_per_flight else "workers reused, fresh state per flight"
    print(
        f"{n} paper flights of {c['duration_s']:g} s ({len(CONFIGS)} configurations × {a.seeds} seeds) on "
        f"{c['workers']} workers ({mode})"
    )
    print(f"  campaign wall time  {c['wall_seconds']:.1f} s (pool: planning to last result)")
    print(f"  with the files      {wall:.1f} s" + (" (tables and figures)" if a.out else " (no files)"))
    print(
        f"  flights' own time   {flights:.1f} s summed, {flights / n:.2f} s a flight "
        f"({c['duration_s'] * n / flights:.0f}× real time a flight)"
    )
    print(f"  speed-up            {flights / c['wall_seconds']:.2f}× over one core's sum")
    print(f"  target              < {TARGET_S:g} s: {'met' if wall < TARGET_S else 'NOT met'}")
    if r.raised:
        print(f"  {r.raised} flight(s) raised")


if __name__ == "__main__":
    main()

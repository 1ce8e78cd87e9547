"""What the adaptive law buys when a rotor loses effectiveness mid-mission: ASMC (the paper's gains, and a faster
adaptation) against the PD baseline, on the same box mission and the same seed, in-process and in lockstep.

Prints, per controller and loss: attitude error against the shaped command after the failure (rms and max),
the final Ka, whether every waypoint was reached, and the final altitude. Run: python tests/bench/bench_rotor_loss.py
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from autopilot.common.failures import Scheduled, parse
from sim import runner, scenario
from sim.summary import quat_angle

BOX = (
    (0.0, 0.0, 2.0, 0.5236),
    (5.0, 0.0, 2.0, 0.5236),
    (5.0, 5.0, 2.0, 0.0),
    (0.0, 5.0, 2.0, 0.0),
    (0.0, 0.0, 2.0, 0.0),
)
CONTROLLERS = (
    ("ASMC, paper gains (Γ = 0.01)", "asmc", {}),
    ("ASMC, Γ = 5", "asmc", {"asmc": {"Gamma": [5.0, 5.0, 5.0]}}),
    ("ASMC, flight-stack preset", "asmc", {"asmc": {"preset": "flight_stack"}}),
    ("PD baseline", "pd", {}),
)


def fly(controller: str, tables: dict, loss: float, at: float, duration: float) -> dict:
    faults = (Scheduled(at, parse("motor", "wrong", 1, 1.0 - loss)),) if loss > 0 else ()
    sc = replace(
        scenario.paper(),
        waypoints=BOX,
        duration=duration,
        controller=controller,
        controller_tables=tables,
        faults=faults,
    )
    r = runner.fly(sc)
    log = r.log
    after = log["t"] >= at
    err = np.degrees(quat_angle(log["q"][after], log["q_ref"][after]))
    ka = log["Ka"][-1] if controller == "asmc" else None
    rms = float(np.sqrt(np.mean(err**2)))
    return {
        "rms": rms,
        "max": float(err.max()),
        "done": r.summary["all_waypoints_reached"],
        "z": float(-log["position"][-1, 2]),
        "ka": ka,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--losses", type=float, nargs="+", default=[0.0, 0.1, 0.3], help="shares of rotor 1's thrust lost")
    p.add_argument("--at", type=float, default=10.0, help="s into the flight")
    p.add_argument("--duration", type=float, default=45.0)
    a = p.parse_args()
    print(
        f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}"
    )
    print(f"box mission, rotor 1 loses the given share of its thrust at t = {a.at:g} s, {a.duration:g} s flights\n")
    print(f"{'controller':32} {'loss':>5} {'rms °':>7} {'max °':>7} {'mission':>8} {'final z m':>9}  Ka at the end")
    for loss in a.losses:
        for name, controller, tables in CONTROLLERS:
            r = fly(controller, tables, loss, a.at, a.duration)
            ka = "" if r["ka"] is None else " ".join(f"{x:.2f}" for x in r["ka"])
            done = "yes" if r["done"] else "no"
            print(f"{name:32} {loss:5.0%} {r['rms']:7.2f} {r['max']:7.1f} {done:>8} {r['z']:9.2f}  {ka}")


if __name__ == "__main__":
    main()

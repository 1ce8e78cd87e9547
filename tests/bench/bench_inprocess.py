"""Benchmark (not a test): in-process speed of the paper scenario, per control step and per physics step.

    python tests/bench/bench_inprocess.py [--repeat 5] [--cpu]

Prints the real-time factor of the whole closed loop (plant, sensors, codec, flight controller, logging) and the
cost of its parts, with the machine it ran on. ``--cpu`` measures the parts in this thread's CPU time (the
clock's own cost subtracted) and the real-time factor in process CPU time, for a machine other jobs load: wall
time then counts the time the scheduler gave to others. Target: ≥ 280× real time on one core (≤ 35 µs a step).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the tree it is in (a compiled copy, or the source)

from autopilot.common.simlink.messages import delivered
from autopilot.flight_controller import FlightController
from sim import runner, scenario
from sim.campaign.output import build, machine
from sim.simulation import Simulation


def _clock_cost(pc) -> float:
    """Seconds one reading of the clock costs (what each part's sum is charged for its own two readings)."""
    n = 20000
    t0 = pc()
    for _ in range(n):
        pc()
    return (pc() - t0) / n


def parts(sc: scenario.Scenario, pc=time.perf_counter) -> dict[str, float]:
    """µs per control step spent in each part of the loop (one run)."""
    sim = Simulation(sc)
    fc = FlightController(runner.flight_controller_config(sc), runner.mission(sc), auto_start=True)
    acc = dict.fromkeys(("sensors", "codec", "flight controller", "plant + log"), 0.0)
    n = 0
    while not sim.done:
        t0 = pc()
        msgs = sim.sensor_messages()
        t1 = pc()
        inputs = runner.through_codec(msgs)
        t2 = pc()
        act, st = fc.step(*inputs)
        t3 = pc()
        act, st = delivered(act), delivered(st)
        t4 = pc()
        sim.apply(act, st)
        t5 = pc()
        acc["sensors"] += t1 - t0
        acc["codec"] += (t2 - t1) + (t4 - t3)
        acc["flight controller"] += t3 - t2
        acc["plant + log"] += t5 - t4
        n += 1
    c = _clock_cost(pc)
    charged = {"sensors": 1, "codec": 2, "flight controller": 1, "plant + log": 1}  # clock readings inside each
    return {k: (v / n - charged[k] * c) * 1e6 for k, v in acc.items()}


def physics_only(sc: scenario.Scenario, steps: int = 20000) -> float:
    sim = Simulation(sc)
    plant, st = sim.plant, sim.state
    w = (sc.vehicle.hover_thrust / (4 * sc.vehicle.kf)) ** 0.5
    st = st._replace(position=(0.0, 0.0, -10.0), rotors=(w,) * 4, on_ground=False)
    cmd = (w * 1.01, w * 0.99, w, w)
    t0 = time.perf_counter()
    for _ in range(steps):
        st = plant.step(st, cmd).state
    return (time.perf_counter() - t0) / steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--cpu", action="store_true", help="CPU time instead of wall time (a loaded machine)")
    args = ap.parse_args()
    sc = scenario.paper()
    print(f"machine: {machine()}; build: {build()}")
    rtf, cpu = [], []
    for _ in range(args.repeat):
        c0 = time.process_time()
        rtf.append(runner.fly(sc).summary["real_time_factor"])
        cpu.append(sc.duration / (time.process_time() - c0))
    print(
        f"paper scenario, ASMC, in-process closed loop: real-time factor median {statistics.median(rtf):.0f}× "
        f"(min {min(rtf):.0f}×, max {max(rtf):.0f}×, {args.repeat} runs of 30 s simulated)"
    )
    print(
        f"  in CPU time: median {statistics.median(cpu):.0f}× (max {max(cpu):.0f}×), "
        f"{sc.duration / statistics.median(cpu) / sc.steps * 1e6:.1f} µs a step, summary included"
    )
    pd = runner.fly(sc, "pd").summary["real_time_factor"]
    print(f"paper scenario, PD baseline: {pd:.0f}×")
    p = parts(sc, time.thread_time if args.cpu else time.perf_counter)
    total = sum(p.values())
    clock = "CPU" if args.cpu else "wall"
    print(f"µs per control step ({clock}): {total:.1f} total = " + ", ".join(f"{k} {v:.1f}" for k, v in p.items()))
    print(f"µs per physics step (plant.step alone, {sc.substeps} RK4 sub-step per 10 ms): {physics_only(sc):.1f}")


if __name__ == "__main__":
    main()

"""Benchmark (not a test): what ULog logging costs the 100 Hz control loop, its memory over a long flight, and how
fast a log downloads through MAVSDK.

    python tests/bench/bench_logging.py [--minutes 10] [--profile 1] [--download]

Cost: the paper scenario flown in-process for ``minutes`` simulated minutes with SDLOG_MODE 2 (logging every step
from boot), the logger's step (snapshot + due topics + file writes) timed apart from the flight controller's step;
printed as µs per step and as a share of the 10 ms period (target ≤ 5 %), with the log's size and data rate.
Memory: the process's peak RSS after the first simulated minute and at the end (the logger streams to disk, so it
must not grow). ``--download``: a real simulator + autopilot (lockstep, ×3), a take-off, a minute's hold and a landing,
then MAVSDK 4.1.0's ``log_files`` download of it, in kB/s (target ≥ 200 kB/s).

Measured on 2 shared cores (Xeon, Python 3.11, loaded by other jobs), 10 simulated minutes, SDLOG_PROFILE 1: see
docs/logs.md (Cost).
"""

from __future__ import annotations

import argparse
import asyncio
import resource
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from autopilot import sdlog
from autopilot.flight_controller import FlightController
from autopilot.params import ParamStore
from autopilot.ulog.logger import Logger, defaults, param_rows
from autopilot.ulog.topics import LogInput
from sim import runner
from sim.campaign.output import machine
from sim.simulation import Simulation


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def cost(minutes: float, profile: int, root: Path) -> dict[str, float]:
    sc = replace(runner.load("paper"), duration=minutes * 60)
    sim = Simulation(sc)
    cfg = runner.flight_controller_config(sc)
    cfg = replace(cfg, logger=replace(cfg.logger, mode=sdlog.BOOT_UNTIL_SHUTDOWN, profile=profile))
    fc = FlightController(cfg, runner.mission(sc), auto_start=True)
    store = ParamStore(fc)
    logger = Logger(root, lambda: fc.config.logger, param_rows(store, defaults(store)), 1)
    pc = time.perf_counter
    t_fc = t_log = 0.0
    n = 0
    rss_1min = 0.0
    while not sim.done:
        msgs = sim.sensor_messages()
        sensor, gps, odom = runner.through_codec(msgs)
        t0 = pc()
        act, state = fc.step(sensor, gps, odom)
        t1 = pc()
        logger.step(LogInput.of(fc, sensor.time_usec, gps, state.values, 1))
        t2 = pc()
        t_fc += t1 - t0
        t_log += t2 - t1
        n += 1
        if n == 6000:
            rss_1min = _rss_mb()
        sim.apply(act, state)
    logger.close()
    (path,) = logger.logs()
    size = path.stat().st_size
    return {"steps": n, "fc_us": t_fc / n * 1e6, "log_us": t_log / n * 1e6,
            "log_share_of_period_pct": t_log / n / sc.control_period * 100, "log_share_of_fc_pct": t_log / t_fc * 100,
            "log_MB": size / 1e6, "log_kB_per_s": size / 1e3 / (minutes * 60), "rss_1min_MB": rss_1min,
            "rss_end_MB": _rss_mb()}  # fmt: skip


async def _download(port: int, storage: Path, out: Path) -> tuple[int, float]:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action.action import ActionAsync
    from mavsdk.asyncio.plugins.log_files.log_files import LogFilesAsync
    from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync

    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        telemetry, action, logs = TelemetryAsync(system), ActionAsync(system), LogFilesAsync(system)
        async for h in telemetry.subscribe_health():
            if h.is_armable:
                break
        await action.set_takeoff_altitude(5.0)
        await action.arm()
        await action.takeoff()
        await asyncio.sleep(20.0)  # ×3 simulated: about a simulated minute in the air
        await action.land()
        async for armed in telemetry.subscribe_armed():
            if not armed:
                break
        await asyncio.sleep(1.0)
        (entry,) = await logs.get_entries()
        t0 = time.perf_counter()
        async for _ in logs.download_log_file(entry, str(out)):
            pass
        return entry.size_bytes, time.perf_counter() - t0


def download(root: Path) -> dict[str, float]:
    from tests.support.procs import Proc, autopilot_args, free_port, sim_args, udp_port

    zp, up = free_port(), udp_port()
    procs = [Proc("sim", sim_args(zp, "--speed", "3", "--duration", "600", "--no-figure"), root),
             Proc("autopilot", autopilot_args(zp, "--storage", str(root / "vehicle"), "--mavlink",
                                              f"api=udpout:127.0.0.1:{up}"), root)]  # fmt: skip
    try:
        size, seconds = asyncio.run(_download(up, root / "vehicle", root / "down.ulg"))
    finally:
        for p in procs:
            p.stop()
    return {"bytes": size, "seconds": seconds, "kB_per_s": size / 1e3 / seconds}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, default=10.0, help="simulated minutes flown (default 10)")
    p.add_argument("--profile", type=int, default=sdlog.PROFILE_DEFAULT, help="SDLOG_PROFILE (default 1)")
    p.add_argument("--download", action="store_true", help="also measure a MAVSDK log download")
    args = p.parse_args()
    print(machine())
    with tempfile.TemporaryDirectory() as tmp:
        r = cost(args.minutes, args.profile, Path(tmp))
        print(
            f"logging cost over {r['steps']} steps: {r['log_us']:.1f} µs/step = "
            f"{r['log_share_of_period_pct']:.2f} % of the 10 ms period ({r['log_share_of_fc_pct']:.1f} % of the "
            f"flight controller's {r['fc_us']:.0f} µs); log {r['log_MB']:.1f} MB, {r['log_kB_per_s']:.1f} kB/s "
            f"of flight; peak RSS {r['rss_1min_MB']:.1f} MB after 1 min, {r['rss_end_MB']:.1f} MB at the end"
        )
        if args.download:
            d = download(Path(tmp))
            print(f"MAVSDK log_files download: {d['bytes']} bytes in {d['seconds']:.2f} s = {d['kB_per_s']:.0f} kB/s")


if __name__ == "__main__":
    main()

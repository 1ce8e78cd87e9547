"""Benchmark (not a test): the MAVLink side with a pymavlink client over loopback UDP.

    python tests/bench/bench_mavlink.py

Prints COMMAND_ACK latency, mission upload time for 10/100/500 items (target: 100 items < 1 s), telemetry rates
achieved against requested, and the autopilot process's CPU use, with the machine and its load.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MAVLINK20", "1")

from tests.bench.bench_inprocess import machine  # noqa: E402
from tests.support.mavlink import Client, _wp, m, upload  # noqa: E402
from tests.support.procs import free_port, udp_port  # noqa: E402


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> None:
    print(f"machine: {machine()}")
    zp, up = free_port(), udp_port()
    with tempfile.TemporaryDirectory() as d:
        sim = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "sim",
                "--listen",
                f"tcp/127.0.0.1:{zp}",
                "--speed",
                "1",
                "--duration",
                "3600",
                "--no-figure",
            ],
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
            stderr=open(Path(d) / "sim.err", "w"),
        )
        ap = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "autopilot",
                "--connect",
                f"tcp/127.0.0.1:{zp}",
                "--mavlink",
                f"api=udpout:127.0.0.1:{up}",
            ],
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
            stderr=open(Path(d) / "ap.err", "w"),
        )
        c = Client(up)
        try:
            c.recv(
                ["SYS_STATUS"],
                timeout=30,
                cond=lambda s: s.onboard_control_sensors_health & m.MAV_SYS_STATUS_PREARM_CHECK,
            )
            lat = []
            for _ in range(200):
                t = time.perf_counter()
                c.command(m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_VFR_HUD, 0)
                lat.append(time.perf_counter() - t)
            lat.sort()
            print(
                f"COMMAND_ACK latency (200 commands): p50 {statistics.median(lat) * 1e3:.2f} ms, "
                f"p99 {lat[int(0.99 * len(lat))] * 1e3:.2f} ms, max {lat[-1] * 1e3:.2f} ms"
            )
            for n in (10, 100, 500):
                items = [_wp(i, i * 0.5, 0.0, 2.0) for i in range(n)]
                t = time.perf_counter()
                result, _ = upload(c, items)
                dt = time.perf_counter() - t
                print(f"mission upload, {n} items: {dt:.3f} s ({'accepted' if result == 0 else result})")
            for msg_id, name, hz in (
                (m.MAVLINK_MSG_ID_ATTITUDE, "ATTITUDE", 100.0),
                (m.MAVLINK_MSG_ID_LOCAL_POSITION_NED, "LOCAL_POSITION_NED", 30.0),
                (m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, "GLOBAL_POSITION_INT", 20.0),
            ):
                c.command(m.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
            c.drain()
            counts: dict[str, int] = {}
            cpu0, t0 = cpu_seconds(ap.pid), time.monotonic()
            while time.monotonic() - t0 < 10.0:
                msg = c.conn.recv_match(blocking=True, timeout=0.1)
                if msg is not None:
                    counts[msg.get_type()] = counts.get(msg.get_type(), 0) + 1
            wall = time.monotonic() - t0
            cpu = cpu_seconds(ap.pid) - cpu0
            for name, hz in (
                ("ATTITUDE", 100.0),
                ("LOCAL_POSITION_NED", 30.0),
                ("GLOBAL_POSITION_INT", 20.0),
                ("HEARTBEAT", 1.0),
                ("SYS_STATUS", 5.0),
            ):
                print(f"  {name}: {counts.get(name, 0) / wall:.1f} Hz achieved, {hz:g} Hz requested")
            print(f"autopilot CPU while streaming (simulation at 1x, lockstep): {100 * cpu / wall:.1f} % of one core")
        finally:
            c.close()
            for p in (ap, sim):
                p.terminate()
                p.wait(10)


if __name__ == "__main__":
    main()

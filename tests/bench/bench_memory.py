"""Benchmark (not a test): resident memory of the simulator and the autopilot over a long lockstep session.

    python tests/bench/bench_memory.py [--minutes 60] [--early 5] [--every 5] [--root DIR] [--no-mavlink]

Starts ``python -m sim`` and ``python -m autopilot`` as two real processes over Zenoh on loopback (lockstep, as
fast as they go, the paper scenario with ``--duration`` = ``minutes``), follows the simulator's status key for the
simulated time and reads both processes' VmRSS from /proc/<pid>/status every ``every`` simulated minutes. The
autopilot's two MAVLink links go to loopback ports where this script plays a ground station (it answers with a
1 Hz GCS heartbeat on the gcs link and drains the api link), so the MAVLink side runs as in a real session.

Prints, with the machine: RSS per process at each checkpoint, the growth from ``early`` to ``minutes`` (target
< 5 MB per process for 5 → 60 min), the real-time factor, and the simulator's peak RSS (VmHWM) and time to write
its report at the end. ``--root`` runs the processes from another checkout (e.g. ``git archive HEAD`` unpacked
into a temporary directory) to measure two designs side by side. Figures: docs/benchmarks.md §5.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from tests.bench.bench_inprocess import machine  # noqa: E402
from tests.support.procs import free_port, listener_session, udp_port  # noqa: E402

PY = sys.executable


def proc_kb(pid: int, field: str) -> int | None:
    """A ``VmRSS``-like field of /proc/<pid>/status, kB (None once the process is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


class GroundStation:
    """Plays the GCS on the autopilot's gcs link (1 Hz heartbeat back) and drains its api link."""

    def __init__(self, gcs_port: int, api_port: int) -> None:
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink import mavutil

        self._mavutil = mavutil
        self.gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255, source_component=190)
        self.api = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.api.bind(("127.0.0.1", api_port))
        self.api.settimeout(0.1)
        self.received = 0
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=f, daemon=True) for f in (self._gcs_loop, self._api_loop)]
        for t in self._threads:
            t.start()

    def _gcs_loop(self) -> None:
        mav = self._mavutil.mavlink
        last = 0.0
        while not self._stop.is_set():
            if self.gcs.recv_match(blocking=True, timeout=0.1) is not None:
                self.received += 1
            now = time.monotonic()
            if now - last >= 1.0 and self.received:  # the link's address is known once the vehicle has sent
                last = now
                self.gcs.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def _api_loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.api.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(2)
        self.gcs.close()
        self.api.close()


def run(root: Path, minutes: float, early: float, every: float, mavlink: bool, workdir: Path) -> dict:
    port = free_port()
    duration = minutes * 60.0
    out = workdir / "report"
    sim_cmd = [
        PY,
        "-m",
        "sim",
        "--listen",
        f"tcp/127.0.0.1:{port}",
        "--duration",
        str(duration),
        "--out",
        str(out),
        "--json",
    ]
    ap_cmd = [PY, "-m", "autopilot", "--connect", f"tcp/127.0.0.1:{port}", "--auto-start", "--exit-on-sim-loss"]
    gs = None
    if mavlink:
        gcs_port, api_port = udp_port(), udp_port()
        gs = GroundStation(gcs_port, api_port)
        ap_cmd += ["--mavlink", f"gcs=udpout:127.0.0.1:{gcs_port}", "--mavlink", f"api=udpout:127.0.0.1:{api_port}"]
    else:
        ap_cmd.append("--no-mavlink")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.pop("PYTHONPATH", None)
    sim_out, ap_out = open(workdir / "sim.out", "w"), open(workdir / "autopilot.out", "w")
    sim = subprocess.Popen(sim_cmd, cwd=root, stdout=sim_out, stderr=subprocess.STDOUT, env=env)
    ap = subprocess.Popen(ap_cmd, cwd=root, stdout=ap_out, stderr=subprocess.STDOUT, env=env)
    checkpoints = sorted({early, *(every * i for i in range(1, int(minutes / every) + 1)), minutes})
    rows: list[tuple[float, float, int | None, int | None]] = []  # (target min, sim min, sim kB, autopilot kB)
    lock = threading.Lock()
    pending = list(checkpoints)
    started: list[float] = []

    def on_status(sample) -> None:
        t = json.loads(sample.payload.to_bytes()).get("sim_time_s") or 0.0
        with lock:
            if t > 0 and not started:
                started.append(time.monotonic())
            # the last status comes at t = duration, when the loop has ended but before the report is written
            while pending and t >= pending[0] * 60.0:
                rows.append((pending.pop(0), t / 60.0, proc_kb(sim.pid, "VmRSS"), proc_kb(ap.pid, "VmRSS")))

    session = listener_session(port)
    session.declare_subscriber("vehicle/1/status/sim", on_status)
    t0 = time.monotonic()
    hwm_before_report: int | None = None
    hwm_end: int | None = None
    t_loop_end = t0
    try:
        while sim.poll() is None:
            time.sleep(0.2)
            with lock:
                if not pending and hwm_before_report is None:
                    hwm_before_report = proc_kb(sim.pid, "VmHWM")
                    t_loop_end = time.monotonic()
            hwm = proc_kb(sim.pid, "VmHWM")
            if hwm is not None:
                hwm_end = hwm
        t_end = time.monotonic()
        ap.wait(30)
    finally:
        session.close()
        for p in (sim, ap):
            if p.poll() is None:
                p.terminate()
                p.wait(10)
        if gs is not None:
            gs.close()
        sim_out.close()
        ap_out.close()
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else {}
    wall = (t_loop_end - started[0]) if started and hwm_before_report is not None else t_end - t0
    return {
        "rows": rows,
        "wall": wall,
        "sim_exit": sim.returncode,
        "ap_exit": ap.returncode,
        "hwm_before_report": hwm_before_report,
        "hwm_end": hwm_end,
        "report_s": t_end - t_loop_end if hwm_before_report is not None else None,
        "log_npz_mb": (out / "log.npz").stat().st_size / 1e6 if (out / "log.npz").exists() else None,
        "summary": summary,
        "gcs_messages": gs.received if gs is not None else None,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, default=60.0, help="simulated minutes (default 60)")
    p.add_argument("--early", type=float, default=5.0, help="the early checkpoint, simulated minutes (default 5)")
    p.add_argument("--every", type=float, default=5.0, help="checkpoint spacing, simulated minutes (default 5)")
    p.add_argument("--root", type=Path, default=ROOT, help="checkout whose sim and autopilot to run (default this)")
    p.add_argument("--no-mavlink", action="store_true", help="run the autopilot without its MAVLink interface")
    args = p.parse_args()
    print(f"machine: {platform.platform()}, {machine()}")
    print(f"code: {args.root}")
    with tempfile.TemporaryDirectory(prefix="bench-memory-") as tmp:
        r = run(args.root.resolve(), args.minutes, args.early, args.every, not args.no_mavlink, Path(tmp))
        if r["sim_exit"] not in (0, 1):  # the run stopped early: say why
            for name in ("sim.out", "autopilot.out"):
                text = (Path(tmp) / name).read_text()
                print(f"--- {name} (last 3000 characters, of {len(text)})\n{text[-3000:]}")
    print(
        f"lockstep over Zenoh, paper scenario for {args.minutes:g} simulated minutes: "
        f"{args.minutes * 60 / r['wall']:.1f}× real time ({r['wall']:.0f} s wall); exit codes sim {r['sim_exit']}, "
        f"autopilot {r['ap_exit']}; MAVLink messages received by the ground station {r['gcs_messages']}"
    )
    print(f"{'sim min':>8} {'simulator RSS MB':>17} {'autopilot RSS MB':>17}")
    by_target = {}
    for target, at, s_kb, a_kb in r["rows"]:
        by_target[target] = (s_kb, a_kb)
        fmt = lambda kb: f"{kb / 1024:17.1f}" if kb is not None else f"{'gone':>17}"  # noqa: E731
        print(f"{at:8.1f} {fmt(s_kb)} {fmt(a_kb)}")
    e, f = by_target.get(args.early), by_target.get(args.minutes)
    if e and f:
        for i, name in enumerate(("simulator", "autopilot")):
            if e[i] is not None and f[i] is not None:
                print(
                    f"{name}: RSS at {args.minutes:g} min − at {args.early:g} min = {(f[i] - e[i]) / 1024:+.2f} MB "
                    f"(target < 5 MB)"
                )
    if r["hwm_before_report"] is not None:
        print(
            f"simulator peak RSS (VmHWM): {r['hwm_before_report'] / 1024:.1f} MB during the flight, "
            f"{r['hwm_end'] / 1024:.1f} MB after writing the report ({r['report_s']:.1f} s; log.npz "
            f"{r['log_npz_mb']:.1f} MB)"
        )
    s = r["summary"]
    if s:
        print(
            f"summary: sim_seconds {s.get('sim_seconds')}, log {s.get('log')}, "
            f"link steps {s.get('link', {}).get('steps')}"
        )


if __name__ == "__main__":
    main()

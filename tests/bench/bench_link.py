"""Benchmark (not a test): the simulator link over Zenoh with the real processes.

    python tests/bench/bench_link.py [--runs 3] [--realtime-minutes 5] [--skip-faults]

Prints, with the machine and its load:
- lockstep speed of the paper mission over Zenoh (target ≥ 20× real time) and the per-step round trip;
- fault detection: time from kill -9 / SIGSTOP of the autopilot to the simulator noticing (target 0.5 s), and
  shutdown time after SIGINT (launcher + spawned autopilot) and SIGTERM (target 2 s);
- real-time mode over a long flight: control-loop period p50/p99/max, period error, deadline misses and
  sensor-to-actuator latency (target p99 period error ≤ 1 ms on an idle machine).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from tests.bench.bench_inprocess import machine  # noqa: E402
from tests.support.procs import free_port, listener_session  # noqa: E402

PY = sys.executable


def _popen(args: list[str], out: Path) -> subprocess.Popen:
    return subprocess.Popen([PY, *args], cwd=ROOT, stdout=open(out, "w"), stderr=subprocess.STDOUT)


def lockstep(runs: int) -> None:
    rtf, p50, p99 = [], [], []
    for _ in range(runs):
        port = free_port()
        r = subprocess.run(
            [PY, "-m", "sim", "--listen", f"tcp/127.0.0.1:{port}", "--spawn-autopilot", "--json", "--no-figure"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )
        s = json.loads(r.stdout)
        rtf.append(s["real_time_factor"])
        lat = s["link"]["sensor_to_actuator_ms"]
        p50.append(lat["p50"])
        p99.append(lat["p99"])
    print(
        f"lockstep over Zenoh, paper mission (30 s): real-time factor median {statistics.median(rtf):.1f}× "
        f"(runs: {', '.join(f'{x:.1f}' for x in rtf)}); simulator-side round trip per step p50 "
        f"{statistics.median(p50):.3f} ms, p99 {statistics.median(p99):.3f} ms"
    )


def _start_pair(tmp: Path, port: int, sim_extra: list[str], ap_extra: list[str]):
    out = tmp / f"report-{port}"
    sim = _popen(
        ["-m", "sim", "--listen", f"tcp/127.0.0.1:{port}", "--out", str(out), "--no-figure", "--json", *sim_extra],
        tmp / f"sim-{port}.out",
    )
    ap = _popen(
        ["-m", "autopilot", "--connect", f"tcp/127.0.0.1:{port}", "--auto-start", *ap_extra], tmp / f"ap-{port}.out"
    )
    return sim, ap, out


def _wait_sim_time(port: int, t: float, timeout: float = 60.0) -> None:
    s = listener_session(port)
    latest: dict = {}
    s.declare_subscriber("vehicle/1/status/sim", lambda x: latest.update(json.loads(x.payload.to_bytes())))
    deadline = time.monotonic() + timeout
    while (latest.get("sim_time_s") or 0.0) < t and time.monotonic() < deadline:
        time.sleep(0.05)
    s.close()


def faults(tmp: Path) -> None:
    for sig, name in ((signal.SIGKILL, "kill -9"), (signal.SIGSTOP, "SIGSTOP")):
        port = free_port()
        sim, ap, out = _start_pair(tmp, port, ["--speed", "1"], [])
        _wait_sim_time(port, 2.0)
        t_sig = time.time()
        os.kill(ap.pid, sig)
        sim.wait(30)
        events = json.loads((out / "summary.json").read_text())["link"]["events"]
        lost = next(e for e in events if e["event"] in ("autopilot_lost", "lockstep_stopped"))
        print(f"autopilot {name} in lockstep: simulator noticed after {lost['wall'] - t_sig:.3f} s ({lost['event']})")
        os.kill(ap.pid, signal.SIGCONT)
        ap.kill()
        ap.wait()
    # shutdown times
    port = free_port()
    sim = _popen(
        [
            "-m",
            "sim",
            "--listen",
            f"tcp/127.0.0.1:{port}",
            "--spawn-autopilot",
            "--speed",
            "1",
            "--no-figure",
            "--out",
            str(tmp / "sigint"),
        ],
        tmp / "sigint.out",
    )
    _wait_sim_time(port, 2.0)
    t = time.monotonic()
    sim.send_signal(signal.SIGINT)
    sim.wait(30)
    print(
        f"SIGINT to the launcher: simulator, spawned autopilot and report done in {time.monotonic() - t:.3f} s "
        f"(exit {sim.returncode})"
    )
    ap = _popen(["-m", "autopilot", "--connect", f"tcp/127.0.0.1:{free_port()}"], tmp / "sigterm.out")
    time.sleep(2.0)
    t = time.monotonic()
    ap.send_signal(signal.SIGTERM)
    ap.wait(30)
    print(f"SIGTERM to an autopilot: exited in {time.monotonic() - t:.3f} s (exit {ap.returncode})")


def realtime(tmp: Path, minutes: float) -> None:
    port = free_port()
    duration = minutes * 60.0
    sim, ap, out = _start_pair(tmp, port, ["--realtime", "--duration", str(duration)], ["--realtime"])
    s = listener_session(port)
    status: dict = {}
    s.declare_subscriber("vehicle/1/status/autopilot", lambda x: status.update(json.loads(x.payload.to_bytes())))
    load_before = os.getloadavg()
    sim.wait(duration + 120)
    time.sleep(1.5)
    s.close()
    ap.terminate()
    ap.wait(10)
    load_after = os.getloadavg()
    loop = status.get("loop") or {}
    link = json.loads((out / "summary.json").read_text())["link"]
    print(
        f"real time, {minutes:g} min flight (load avg 1/5 min before {load_before[0]:.2f}/{load_before[1]:.2f}, "
        f"after {load_after[0]:.2f}/{load_after[1]:.2f}):"
    )
    for key in ("period_ms", "period_error_ms", "sensor_to_actuator_latency_ms"):
        v = loop.get(key)
        if v:
            print(f"  autopilot {key}: p50 {v['p50']:.3f}, p99 {v['p99']:.3f}, max {v['max']:.3f} (n={v['n']})")
    print(f"  deadline misses {loop.get('deadline_misses')}, stale inputs {loop.get('stale_inputs')}")
    rt = link.get("sensor_to_actuator_ms")
    if rt:
        print(
            f"  simulator-side sensor→actuator round trip: p50 {rt['p50']:.3f}, p99 {rt['p99']:.3f}, "
            f"max {rt['max']:.3f} ms"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--realtime-minutes", type=float, default=5.0)
    ap.add_argument("--skip-faults", action="store_true")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        lockstep(args.runs)
        if not args.skip_faults:
            faults(tmp)
        if args.realtime_minutes > 0:
            realtime(tmp, args.realtime_minutes)


if __name__ == "__main__":
    main()

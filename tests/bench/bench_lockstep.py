"""Benchmark (not a test): lockstep speed over Zenoh, directly and through a router, beside its ping-pong floor.

    python tests/bench/bench_lockstep.py [--runs 5] [--steps 3000]

Each run, interleaved so that the machine's load falls alike on all four:
- **lockstep, direct**: ``python -m sim --spawn-autopilot`` flies the paper mission (30 s simulated) as fast as the
  link allows; its summary gives the real-time factor and the simulator's round trip per step;
- **ping-pong, direct**: two Python processes with the same Zenoh set-up (peer to peer on loopback, the same
  publishers: BLOCK, REAL_TIME, the step's last message express, the rest batched; a main thread blocked on a
  Zenoh FIFO channel, autopilot.common.simlink.inbox, as both nodes wait) exchange, per step, frames of exactly
  the sizes of one lockstep step (ODOMETRY + HIL_SENSOR one way, DEBUG_FLOAT_ARRAY + HIL_ACTUATOR_CONTROLS back),
  and nothing else: no plant, no controller, no MAVLink. Its round trip is the floor of one lockstep step in Python;
- the same two through a Zenoh router (``python -m sim.router``), simulator and autopilot (and ping and pong) its
  clients.

Prints the medians: real-time factor and ms per step of lockstep, the floor's ms per step and the factor it would
allow, and how close each lockstep step comes to its floor (step / floor), with the machine and its load. Targets:
lockstep ≥ 20× directly; through the router ≥ 20× or within 1.25× of the router's floor.
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import zenoh  # noqa: E402

from autopilot.common.simlink.inbox import Inbox, Waker  # noqa: E402
from autopilot.common.simlink.messages import (  # noqa: E402
    STATE_SIZE,
    ActuatorControls,
    ControllerState,
    HilSensor,
    Odometry,
    encode,
)
from autopilot.common.simlink.transport import publisher  # noqa: E402
from sim.campaign.output import machine  # noqa: E402
from sim.stack import client_config, free_ports  # noqa: E402

PY = sys.executable
PERIOD_S = 0.01
PING, PONG = "bench/lockstep/ping", "bench/lockstep/pong"


def frames() -> tuple[bytes, bytes, bytes, bytes]:
    """One step's frames at their real sizes: odometry and sensors one way, controller state and motors back."""
    odom = encode(Odometry(1, (0.1, 0.2, -1.0), (1.0, 0.0, 0.0, 0.0), (0.1, 0.1, 0.1), (0.01, 0.02, 0.03)))
    imu = encode(HilSensor(1, (0.1, 0.2, -9.8), (0.01, 0.02, 0.03), (0.2, 0.0, 0.4), 1013.0, 488.0, 15.0))
    state = encode(ControllerState(1, tuple(0.1 + i for i in range(STATE_SIZE))))
    motors = encode(ActuatorControls(1, (0.5, 0.51, 0.52, 0.53), True))
    return odom, imu, state, motors


def session(endpoint: str, role: str, routed: bool) -> zenoh.Session:
    if routed:
        c = zenoh.Config.from_json5(client_config())
        c.insert_json5("connect/endpoints", json.dumps([endpoint]))
    else:
        c = zenoh.Config()
        c.insert_json5("mode", '"peer"')
        c.insert_json5("scouting/multicast/enabled", "false")
        key = "listen/endpoints" if role == "pong" else "connect/endpoints"
        c.insert_json5(key, json.dumps([endpoint]))
        if role == "ping":
            c.insert_json5("listen/endpoints", "[]")
    return zenoh.open(c)


def pong(endpoint: str, routed: bool) -> None:
    """The autopilot's side: on each step's last frame, answer with the state (batched) and the motors (express)."""
    odom, imu, state, motors = frames()
    s = session(endpoint, "pong", routed)
    inbox = Inbox(s, f"{PING}/**", f"{PING}/imu")
    state_pub, motor_pub = publisher(s, f"{PONG}/state"), publisher(s, f"{PONG}/motors", trigger=True)
    print("ready", flush=True)
    try:
        with Waker([inbox], 1.0):
            while True:
                frame = inbox.get()
                if frame == b"stop":
                    break
                if len(frame) == len(imu):
                    state_pub.put(state)
                    motor_pub.put(motors)
    finally:
        s.close()


def ping(endpoint: str, routed: bool, steps: int) -> float:
    """The simulator's side: median round trip per step, s (the first 10 % of steps warm up)."""
    odom, imu, state, motors = frames()
    s = session(endpoint, "ping", routed)
    try:
        inbox = Inbox(s, f"{PONG}/**", f"{PONG}/motors")
        odom_pub, imu_pub = publisher(s, f"{PING}/odom"), publisher(s, f"{PING}/imu", trigger=True)
        ctl = s.declare_publisher(f"{PING}/ctl")
        with Waker([inbox], 0.05):
            for _ in range(200):  # until the pong's subscription is matched (a wake: nothing within 50 ms)
                imu_pub.put(imu)
                if inbox.get():
                    break
            time.sleep(0.2)
            while inbox.try_get() is not None:
                pass
            rtts = []
            for _ in range(steps):
                t0 = time.perf_counter()
                odom_pub.put(odom)
                imu_pub.put(imu)
                got = 0
                while got < 2:  # the state and the motors (and any wake between them)
                    if inbox.get():
                        got += 1
                    elif time.perf_counter() - t0 > 5.0:
                        raise RuntimeError("the pong stopped answering")
                rtts.append(time.perf_counter() - t0)
            ctl.put(b"stop")
            time.sleep(0.1)
        return statistics.median(rtts[steps // 10 :])
    finally:
        s.close()


def pingpong(endpoint: str, routed: bool, steps: int) -> float:
    child = subprocess.Popen(
        [PY, __file__, "--pong", endpoint] + (["--routed"] if routed else []),
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "ready"
        time.sleep(0.3)
        return ping(endpoint, routed, steps)
    finally:
        try:
            child.wait(5)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def lockstep(tmp: Path, routed_to: str | None) -> tuple[float, float]:
    """Real-time factor and simulator-side round trip p50 (ms) of the paper mission."""
    (port,) = free_ports(socket.SOCK_STREAM)
    if routed_to is None:  # the spawned autopilot connects to where the simulator listens
        zen, ap_args = ["--listen", f"tcp/127.0.0.1:{port}"], []
    else:  # both clients of the router (the spawned autopilot gets the file, and the router to connect to)
        cfg = tmp / "client.json5"
        cfg.write_text(client_config() + "\n")
        zen, ap_args = (
            ["--zenoh-config", str(cfg), "--connect", routed_to],
            ["--autopilot-arg=--connect", f"--autopilot-arg={routed_to}"],
        )
    # MAVLink stays on (PX4 SITL's default endpoints), as a user runs it
    r = subprocess.run(
        [PY, "-m", "sim", *zen, "--spawn-autopilot", *ap_args, "--json", "--no-figure"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    if r.returncode != 0:
        raise RuntimeError(f"lockstep run failed ({r.returncode}): {r.stderr[-2000:]}")
    s = json.loads(r.stdout)
    return s["real_time_factor"], s["link"]["sensor_to_actuator_ms"]["p50"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="runs of each of the four (default 5)")
    ap.add_argument("--steps", type=int, default=3000, help="ping-pong steps per run (default 3000, as the mission)")
    ap.add_argument("--pong", help=argparse.SUPPRESS)
    ap.add_argument("--routed", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.pong:
        pong(args.pong, args.routed)
        return
    print(f"machine: {machine()}")
    results: dict[str, list[float]] = {k: [] for k in ("rtf", "rtt", "pp", "rtf_r", "rtt_r", "pp_r")}
    (rport,) = free_ports(socket.SOCK_STREAM)
    router_ep = f"tcp/127.0.0.1:{rport}"
    router = subprocess.Popen([PY, "-m", "sim.router", "--listen", router_ep], cwd=ROOT)
    try:
        time.sleep(1.0)
        with tempfile.TemporaryDirectory() as tmp:
            for run in range(args.runs):
                rtf, rtt = lockstep(Path(tmp), None)
                (pport,) = free_ports(socket.SOCK_STREAM)
                pp = pingpong(f"tcp/127.0.0.1:{pport}", False, args.steps)
                rtf_r, rtt_r = lockstep(Path(tmp), router_ep)
                pp_r = pingpong(router_ep, True, args.steps)
                for k, v in zip(results, (rtf, rtt, pp, rtf_r, rtt_r, pp_r), strict=True):
                    results[k].append(v)
                print(
                    f"run {run + 1}: direct {rtf:.1f}× (round trip {rtt:.3f} ms), floor {1e3 * pp:.3f} ms; "
                    f"router {rtf_r:.1f}× (round trip {rtt_r:.3f} ms), floor {1e3 * pp_r:.3f} ms",
                    flush=True,
                )
    finally:
        router.terminate()
        router.wait(10)
    med = {k: statistics.median(v) for k, v in results.items()}
    for name, rtf, rtt, pp in (
        ("direct", med["rtf"], med["rtt"], med["pp"]),
        ("router", med["rtf_r"], med["rtt_r"], med["pp_r"]),
    ):
        step_ms = 1e3 * PERIOD_S / rtf
        print(
            f"{name}: lockstep {rtf:.1f}× = {step_ms:.3f} ms per step (simulator round trip p50 {rtt:.3f} ms); "
            f"ping-pong floor {1e3 * pp:.3f} ms per step (would allow {PERIOD_S / pp:.1f}×); "
            f"step / floor {step_ms / (1e3 * pp):.2f}"
        )
    print(f"medians of {args.runs} runs; machine after: {machine()}")


if __name__ == "__main__":
    main()

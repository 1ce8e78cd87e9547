"""Benchmark (not a test): the bytes one vehicle puts on its Zenoh link, each way, and on its two MAVLink links.

    python tests/bench/bench_zenoh_bytes.py [--seconds 20] [--speed 1] [--realtime] [--router]

One simulator and one autopilot (auto-start, the paper mission: sensor, actuator and controller-state traffic is
the same on the ground and in the air, one set per 10 ms step) on loopback. The autopilot reaches the simulator
through a byte-counting TCP relay, so the "wire" figures are every byte Zenoh writes on the link (its framing,
batching, keep-alives, declarations and status included; IP and TCP headers not). A third Zenoh peer subscribes to
``vehicle/1/**`` and counts each key's payload and attachment bytes, and two UDP sockets count the MAVLink links
(ground station at NORMAL rates, API at ONBOARD rates). Figures are per second of simulated time (lockstep at S×
real time puts S times as many bytes per wall second on the link). With ``--router`` both are Zenoh clients of a
router (run in this process) and the relay sits between the autopilot and the router: the hop that crosses the
network when simulators and autopilots run on different hosts. docs/fleet.md uses the figures for a 100-vehicle plan.
"""

from __future__ import annotations

import argparse
import json
import selectors
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from tests.bench.bench_inprocess import machine  # noqa: E402
from tests.support.procs import free_port, udp_port  # noqa: E402

PY = sys.executable


class CountingRelay(threading.Thread):
    """TCP relay 127.0.0.1:listen → 127.0.0.1:target counting the bytes of each direction (all connections)."""

    def __init__(self, listen: int, target: int) -> None:
        super().__init__(daemon=True)
        self.target = target
        self.server = socket.create_server(("127.0.0.1", listen))
        self.bytes = {"to_target": 0, "from_target": 0}
        self.sel = selectors.DefaultSelector()
        self.sel.register(self.server, selectors.EVENT_READ, None)
        self._done = threading.Event()

    def run(self) -> None:
        while not self._done.is_set():
            for key, _ in self.sel.select(0.2):
                if key.data is None:
                    client, _ = self.server.accept()
                    upstream = socket.create_connection(("127.0.0.1", self.target))
                    for s in (client, upstream):
                        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                    self.sel.register(client, selectors.EVENT_READ, (upstream, "to_target"))
                    self.sel.register(upstream, selectors.EVENT_READ, (client, "from_target"))
                    continue
                peer, direction = key.data
                try:
                    data = key.fileobj.recv(65536)  # type: ignore[union-attr]
                except OSError:
                    data = b""
                if not data:
                    for s in (key.fileobj, peer):
                        try:
                            self.sel.unregister(s)
                        except (KeyError, ValueError):
                            pass
                        s.close()
                    continue
                self.bytes[direction] += len(data)
                peer.sendall(data)

    def stop(self) -> None:
        self._done.set()
        self.join(2)
        for key in list(self.sel.get_map().values()):
            key.fileobj.close()  # type: ignore[union-attr]


class UdpCounter(threading.Thread):
    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.2)
        self.bytes = self.datagrams = 0
        self._done = threading.Event()

    def run(self) -> None:
        while not self._done.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            self.bytes += len(data)
            self.datagrams += 1

    def stop(self) -> None:
        self._done.set()
        self.join(2)
        self.sock.close()


def listener(endpoints: list[str], client: bool = False):
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", '"client"' if client else '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    if not client:
        c.insert_json5("listen/endpoints", "[]")
    c.insert_json5("connect/endpoints", json.dumps(endpoints))
    return zenoh.open(c)


def measure(seconds: float, speed: float, realtime: bool, through_router: bool = False) -> dict:
    from sim.router import open_router
    from sim.stack import client_config

    sim_port, relay_port, ap_port, gcs, api = free_port(), free_port(), free_port(), udp_port(), udp_port()
    tmp = Path(tempfile.mkdtemp(prefix="bench-bytes-"))
    router = open_router((f"tcp/127.0.0.1:{sim_port}",)) if through_router else None
    if router is not None:  # the simulator connects to the router (sim_port), the autopilot to it through the relay
        (tmp / "client.json5").write_text(client_config())
        zcfg = ["--zenoh-config", str(tmp / "client.json5")]
        sim_z = [*zcfg, "--connect", f"tcp/127.0.0.1:{sim_port}"]
        ap_z = [*zcfg, "--connect", f"tcp/127.0.0.1:{relay_port}"]
    else:
        sim_z = ["--listen", f"tcp/127.0.0.1:{sim_port}"]
        ap_z = ["--connect", f"tcp/127.0.0.1:{relay_port}", "--listen", f"tcp/127.0.0.1:{ap_port}"]
    relay = CountingRelay(relay_port, sim_port)
    relay.start()
    counters = {"gcs": UdpCounter(gcs), "api": UdpCounter(api)}
    for c in counters.values():
        c.start()
    pace = ["--realtime"] if realtime else []
    warmup = 2.0
    duration = warmup + seconds * 1.5 + 5.0  # simulated; the window ends well before the flight does
    sim = subprocess.Popen(
        [PY, "-m", "sim", *sim_z, "--speed", f"{speed:g}", "--duration", f"{duration:g}", "--no-figure", *pace],
        cwd=ROOT,
        stdout=open(tmp / "sim.out", "w"),
        stderr=subprocess.STDOUT,
    )
    ap = subprocess.Popen(
        [
            PY,
            "-m",
            "autopilot",
            *ap_z,
            "--auto-start",
            "--exit-on-sim-loss",
            "--mavlink",
            f"gcs=udpout:127.0.0.1:{gcs}",
            "--mavlink",
            f"api=udpout:127.0.0.1:{api}",
            *pace,
        ],
        cwd=ROOT,
        stdout=open(tmp / "ap.out", "w"),
        stderr=subprocess.STDOUT,
    )
    if router is not None:
        session = listener([f"tcp/127.0.0.1:{sim_port}"], client=True)
    else:
        session = listener([f"tcp/127.0.0.1:{sim_port}", f"tcp/127.0.0.1:{ap_port}"])
    lock = threading.Lock()
    per_key: dict[str, list[int]] = defaultdict(lambda: [0, 0])  # key: [messages, bytes]
    sim_time = {"t": 0.0}

    def on_sample(sample) -> None:
        key = str(sample.key_expr)
        size = len(sample.payload.to_bytes()) + (len(sample.attachment.to_bytes()) if sample.attachment else 0)
        with lock:
            per_key[key][0] += 1
            per_key[key][1] += size
            if key.endswith("/status/sim"):
                sim_time["t"] = json.loads(sample.payload.to_bytes()).get("sim_time_s") or 0.0

    session.declare_subscriber("vehicle/1/**", on_sample)
    try:
        deadline = time.monotonic() + 120
        while sim_time["t"] < warmup and time.monotonic() < deadline:
            time.sleep(0.05)
        if sim_time["t"] < warmup:
            raise SystemExit(f"the vehicle did not start: {(tmp / 'sim.out').read_text()[-2000:]}")

        def snap():
            with lock:
                keys = {k: tuple(v) for k, v in per_key.items()}
            return (
                time.monotonic(),
                sim_time["t"],
                keys,
                dict(relay.bytes),
                {n: (c.bytes, c.datagrams) for n, c in counters.items()},
            )

        # status arrives about once a second: start and end the window on a status sample, so sim time is exact
        t0 = snap()
        while snap()[1] == t0[1]:
            time.sleep(0.01)
        start = snap()
        time.sleep(seconds)
        end = snap()
        while snap()[1] == end[1]:
            time.sleep(0.01)
        end = snap()
    finally:
        session.close()
        for p in (sim, ap):
            p.terminate()
        for p in (sim, ap):
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        relay.stop()
        for c in counters.values():
            c.stop()
        if router is not None:
            router.close()
    wall, sim_s = end[0] - start[0], end[1] - start[1]
    keys = {}
    for k, (n1, b1) in end[2].items():
        n0, b0 = start[2].get(k, (0, 0))
        keys[k.removeprefix("vehicle/1/")] = {
            "msgs_per_s": (n1 - n0) / sim_s,
            "bytes_per_s": (b1 - b0) / sim_s,
            "bytes_per_msg": (b1 - b0) / max(1, n1 - n0),
        }
    wire = {d: (end[3][d] - start[3][d]) / sim_s for d in ("to_target", "from_target")}
    udp = {
        n: {
            "bytes_per_s": (end[4][n][0] - start[4][n][0]) / sim_s,
            "datagrams_per_s": (end[4][n][1] - start[4][n][1]) / sim_s,
        }
        for n in counters
    }
    return {
        "wall_s": wall,
        "sim_s": sim_s,
        "keys": keys,
        "wire": {"sim_to_autopilot": wire["from_target"], "autopilot_to_sim": wire["to_target"]},
        "mavlink": udp,
    }


SIM_TO_AP = ("sensors/imu", "sensors/gps", "sensors/truth", "status/sim")
AP_TO_SIM = ("actuators/motors", "controller/state", "failures", "status/autopilot")


def report(r: dict, speed: float, realtime: bool, through_router: bool = False) -> None:
    mode = ("real time" if realtime else f"lockstep at {speed:g}×") + (", through a router" if through_router else "")
    print(
        f"one vehicle, {mode}: {r['sim_s']:.1f} s of simulated time in {r['wall_s']:.1f} s of wall time; "
        "per second of simulated time:"
    )
    print(f"  {'key (vehicle/1/…)':22} {'msgs/s':>8} {'B/msg':>7} {'B/s':>9}")
    totals = {}
    for title, group in (("simulator → autopilot", SIM_TO_AP), ("autopilot → simulator", AP_TO_SIM)):
        total = 0.0
        for k in group:
            v = r["keys"].get(k)
            if v is None:
                continue
            total += v["bytes_per_s"]
            print(f"  {k:22} {v['msgs_per_s']:8.1f} {v['bytes_per_msg']:7.1f} {v['bytes_per_s']:9.0f}")
        totals[title] = total
        print(f"  {title}: payload + attachment {total:,.0f} B/s")
    for title, key in (("simulator → autopilot", "sim_to_autopilot"), ("autopilot → simulator", "autopilot_to_sim")):
        w = r["wire"][key]
        print(
            f"  {title}: on the wire {w:,.0f} B/s = {8 * w / 1e6:.2f} Mbit/s "
            f"(Zenoh overhead {100 * (w / totals[title] - 1):.0f} % over the payload)"
        )
    for n, v in r["mavlink"].items():
        print(
            f"  MAVLink {n} link (UDP payload): {v['bytes_per_s']:,.0f} B/s in {v['datagrams_per_s']:.0f} datagrams/s"
        )
    both = r["wire"]["sim_to_autopilot"] + r["wire"]["autopilot_to_sim"]
    print(
        f"100 vehicles: {100 * r['wire']['sim_to_autopilot'] * 8 / 1e6:.1f} Mbit/s simulator → autopilot, "
        f"{100 * r['wire']['autopilot_to_sim'] * 8 / 1e6:.1f} Mbit/s back ({100 * both * 8 / 1e6:.1f} Mbit/s "
        f"in all, × the lockstep speed); GCS link {100 * r['mavlink']['gcs']['bytes_per_s'] * 8 / 1e6:.2f} Mbit/s "
        f"on one port"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="wall seconds measured (default 20)")
    ap.add_argument("--speed", type=float, default=1.0, help="lockstep pace (default 1× real time)")
    ap.add_argument("--realtime", action="store_true", help="real-time mode instead of lockstep")
    ap.add_argument("--router", action="store_true", help="through a Zenoh router (autopilot-router hop counted)")
    ap.add_argument("--json", action="store_true", help="also print the raw figures as JSON")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    r = measure(args.seconds, args.speed, args.realtime, args.router)
    report(r, args.speed, args.realtime, args.router)
    if args.json:
        print(json.dumps(r))


if __name__ == "__main__":
    main()

"""End to end: simulators and autopilots that reach each other only through a Zenoh router (docs/fleet.md), on
loopback: two vehicles started by hand with the example configurations (as on two hosts), and a SitlStack behind an
in-process router."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

from autopilot.common.mavlink_dialect import mavutil
from sim.router import open_router
from sim.stack import SitlStack, wait_vehicle_healthy
from tests.support.procs import ROOT, free_port, udp_port, wait_for

m = mavutil.mavlink
EXAMPLES = ROOT / "examples" / "zenoh"


def _sockets(pid: int) -> set[str]:
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    return inodes


def tcp_of(pid: int) -> tuple[set[int], set[int]]:
    """(ports it listens on, remote ports of its established connections) of process ``pid``, TCP v4 and v6."""
    mine = _sockets(pid)
    listening, remote = set(), set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            f = line.split()
            if f[9] not in mine:
                continue
            if f[3] == "0A":
                listening.add(int(f[1].rsplit(":", 1)[1], 16))
            elif f[3] == "01":
                remote.add(int(f[2].rsplit(":", 1)[1], 16))
    return listening, remote


class Api:
    """A pymavlink client on one vehicle's API link."""

    def __init__(self, port: int, sysid: int) -> None:
        self.sysid = sysid
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)

    def recv(self, kind: str, timeout: float, cond=lambda msg: True):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.conn.recv_match(type=kind, blocking=True, timeout=0.2)
            if msg is not None and msg.get_srcSystem() == self.sysid and cond(msg):
                return msg
        raise AssertionError(f"vehicle {self.sysid}: no {kind} within {timeout} s")

    def command(self, cmd: int, *params: float) -> int:
        self.recv("HEARTBEAT", 10)
        p = list(params) + [math.nan] * (7 - len(params))
        for _ in range(5):
            self.conn.mav.command_long_send(self.sysid, 1, cmd, 0, *p)
            try:
                return self.recv("COMMAND_ACK", 1.0, lambda a: a.command == cmd).result
            except AssertionError:
                continue
        raise AssertionError(f"vehicle {self.sysid}: no COMMAND_ACK for {cmd}")

    def close(self) -> None:
        self.conn.close()


def test_two_vehicles_fly_with_only_the_router_between_sim_and_autopilot(procs):
    port = free_port()
    router = procs.start(
        "router",
        ["-m", "sim.router", "--zenoh-config", str(EXAMPLES / "router.json5"), "--listen", f"tcp/127.0.0.1:{port}"],
    )
    assert wait_for(lambda: "Zenoh router" in router.output(), 20), router.output()
    connect = ["--connect", f"tcp/127.0.0.1:{port}"]
    vehicles = []
    for vid in (1, 2):
        gcs, api = udp_port(), udp_port()
        sim = procs.start(
            f"sim-{vid}",
            [
                "-m",
                "sim",
                "--vehicle-id",
                str(vid),
                "--zenoh-config",
                str(EXAMPLES / "sim-client.json5"),
                *connect,
                "--speed",
                "3",
                "--duration",
                "600",
                "--no-figure",
            ],
        )
        ap = procs.start(
            f"autopilot-{vid}",
            [
                "-m",
                "autopilot",
                "--vehicle-id",
                str(vid),
                "--zenoh-config",
                str(EXAMPLES / "autopilot-client.json5"),
                *connect,
                "--exit-on-sim-loss",
                "--mavlink",
                f"gcs=udpout:127.0.0.1:{gcs}",
                "--mavlink",
                f"api=udpout:127.0.0.1:{api}",
            ],
        )
        vehicles.append((vid, sim, ap, gcs, api))
    deadline = time.monotonic() + 90

    def check() -> None:
        for _, sim, ap, *_ in vehicles:
            assert sim.popen.poll() is None and ap.popen.poll() is None, sim.output() + ap.output()

    for vid, _, _, gcs, _ in vehicles:
        wait_vehicle_healthy(f"udpin:127.0.0.1:{gcs}", vid, deadline, check)
    # Zenoh clients: nothing listens, and the only TCP connection of each process is the one to the router
    for _, sim, ap, *_ in vehicles:
        for proc in (sim, ap):
            listening, remote = tcp_of(proc.pid)
            assert not listening and remote == {port}, (proc.name, listening, remote)
    # each flies: arm and take off to 2 m on its own API link
    clients = [Api(api, vid) for vid, *_, api in vehicles]
    try:
        for c in clients:
            assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
            assert c.command(m.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 6, 2.0) == m.MAV_RESULT_ACCEPTED
        for c in clients:
            c.recv("GLOBAL_POSITION_INT", 60, lambda p: p.relative_alt > 1500)
    finally:
        for c in clients:
            c.close()
    for _, sim, ap, *_ in vehicles:  # vehicles first: the router outlives them, as in a real deployment
        sim.stop()
        ap.stop()
    router.stop()
    assert router.popen.returncode == 0, router.output()


def test_a_stack_behind_an_in_process_router(tmp_path):
    port = free_port()
    router = open_router((f"tcp/127.0.0.1:{port}",))
    try:
        with SitlStack(speed=3, zenoh_router=f"tcp/127.0.0.1:{port}", log_dir=tmp_path, healthy_timeout=60) as stack:
            ep = stack.vehicles[0]
            assert ep.zenoh_endpoint == f"tcp/127.0.0.1:{port}"
            assert "client" in (tmp_path / "zenoh-client.json5").read_text()
            for name, proc in stack.processes.items():
                listening, remote = tcp_of(proc.pid)
                assert not listening and remote == {port}, (name, listening, remote)
            api = Api(ep.api_port, 1)
            try:
                assert api.recv("HEARTBEAT", 10).autopilot == m.MAV_AUTOPILOT_PX4
            finally:
                api.close()
    finally:
        router.close()

"""End to end: ``python -m sim sitl`` starts a fleet that waits for ground software, says where to connect (JSON),
answers MAVLink on every vehicle's links, and stops with nothing left behind (SIGINT, SIGTERM, a process that dies).

Never on PX4's real ports: CI may run next to a QGC on 14550. The ports are free ones, or explicit non-default ones
picked free by the test."""

from __future__ import annotations

import contextlib
import json
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from autopilot.common.mavlink_dialect import mavutil
from tests.support.procs import ROOT, project_processes, wait_for
from tests.support.procs import gcs as gcs_cli

m = mavutil.mavlink


def consecutive_free_ports(kind: int, count: int) -> int:
    """The first of ``count`` consecutive free loopback ports (checked by binding them all)."""
    for _ in range(100):
        socks = [socket.socket(socket.AF_INET, kind)]
        try:
            socks[0].bind(("127.0.0.1", 0))
            first = socks[0].getsockname()[1]
            if first + count > 65535 or first in (14540, 14550):
                continue
            for port in range(first + 1, first + count):
                s = socket.socket(socket.AF_INET, kind)
                socks.append(s)
                s.bind(("127.0.0.1", port))
            return first
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError(f"no {count} consecutive free ports")


class Fleet:
    """``python -m sim sitl ARGS --json`` with its JSON line read off stdout."""

    def __init__(self, tmp: Path, *args: str) -> None:
        self.err_path = tmp / "sitl.err"
        self._err = open(self.err_path, "w")
        self.p = subprocess.Popen(
            [sys.executable, "-m", "sim", "sitl", "--json", *args],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=self._err,
            text=True,
        )
        self._lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.p.stdout is not None
        for line in self.p.stdout:
            self._lines.put(line)

    def endpoints(self, timeout: float = 120.0) -> dict:
        try:
            return json.loads(self._lines.get(timeout=timeout))
        except queue.Empty:
            raise AssertionError(f"no JSON within {timeout} s:\n{self.stderr()}") from None

    def stderr(self) -> str:
        self._err.flush()
        return self.err_path.read_text(errors="replace")[-4000:]

    def close(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait(10)
        self._err.close()


@contextlib.contextmanager
def fleet(tmp: Path, *args: str):
    f = Fleet(tmp, *args)
    try:
        yield f
    finally:
        f.close()


def running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def assert_all_gone(info: dict) -> None:
    pids = list(info["pids"].values())
    assert wait_for(lambda: not any(running(pid) for pid in pids), 10), [p for p in pids if running(p)]
    endpoints = {v["zenoh"] for v in info["vehicles"]}
    assert not [c for c in project_processes() if any(e in c for e in endpoints)]


def heartbeats(url: str, sysids: set[int], timeout: float = 20.0) -> dict[int, object]:
    """The first autopilot heartbeat of each of ``sysids`` on ``url``."""
    conn = mavutil.mavlink_connection(url, source_system=255, source_component=190)
    got: dict[int, object] = {}
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and set(got) != sysids:
            hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if hb is not None and hb.autopilot == m.MAV_AUTOPILOT_PX4:
                got.setdefault(hb.get_srcSystem(), hb)
    finally:
        conn.close()
    assert set(got) == sysids, (url, set(got), sysids)
    return got


def command(url: str, sysid: int, cmd: int, *params: float) -> int:
    conn = mavutil.mavlink_connection(url, source_system=255, source_component=190)
    try:
        conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5)  # the vehicle sends first: now we know it
        p = list(params) + [0.0] * (7 - len(params))
        for _ in range(5):
            conn.mav.command_long_send(sysid, 1, cmd, 0, *p)
            deadline = time.monotonic() + 1.0
            while time.monotonic() < deadline:
                ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.2)
                if ack is not None and ack.get_srcSystem() == sysid and ack.command == cmd:
                    return ack.result
    finally:
        conn.close()
    raise AssertionError(f"no COMMAND_ACK from {sysid}")


def test_two_vehicles_on_explicit_ports_answer_and_stop_on_sigint(tmp_path):
    gcs = consecutive_free_ports(socket.SOCK_DGRAM, 1)
    api = consecutive_free_ports(socket.SOCK_DGRAM, 2)
    zenoh = consecutive_free_ports(socket.SOCK_STREAM, 2)
    # the paper profile: vehicle 2 stays armed on the ground (px4 disarms it after COM_DISARM_PRFLT, 10 s)
    with fleet(
        tmp_path,
        "--vehicles",
        "2",
        "--speed",
        "2",
        "--gcs-port",
        str(gcs),
        "--api-port",
        str(api),
        "--zenoh-port",
        str(zenoh),
        "--profile",
        "paper",
    ) as f:
        info = f.endpoints()
        one, two = info["vehicles"]
        assert (one["sysid"], two["sysid"]) == (1, 2)
        assert one["gcs_port"] == two["gcs_port"] == gcs  # one ground-station port for the fleet, as PX4 SITL's
        assert (one["api_port"], two["api_port"]) == (api, api + 1)
        assert (one["zenoh"], two["zenoh"]) == (f"tcp/127.0.0.1:{zenoh}", f"tcp/127.0.0.1:{zenoh + 1}")
        assert one["pymavlink"] == f"udpin:127.0.0.1:{gcs}" and one["mavsdk"] == f"udpin://127.0.0.1:{api}"
        assert one["mavproxy"] == f"mavproxy.py --master=udpin:127.0.0.1:{gcs} --target-system 1"
        assert info["mode"] == "lockstep" and info["speed"] == 2.0 and len(info["pids"]) == 4
        # both vehicles on the shared ground-station port, each on its own API port; waiting, not flying
        for hb in heartbeats(one["pymavlink"], {1, 2}).values():
            assert not hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
        heartbeats(one["pymavlink_api"], {1})
        heartbeats(two["pymavlink_api"], {2})
        # a ground station arms vehicle 2 on the shared port; vehicle 1 stays disarmed
        assert command(two["pymavlink"], 2, m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
        assert heartbeats(two["pymavlink_api"], {2})[2].base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
        assert not heartbeats(one["pymavlink_api"], {1})[1].base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
        # `gcs monitor` on the shared port: a row per vehicle (JSON: one snapshot each)
        r = gcs_cli("--url", one["pymavlink"], "--json", "monitor", "--duration", "3", timeout=60)
        assert r.returncode == 0, r.stderr[-2000:]
        snap = json.loads(r.stdout.strip().splitlines()[-1])
        assert [(v["sysid"], v["armed"]) for v in snap["vehicles"]] == [(1, False), (2, True)]
        assert "2 vehicles on this link" in r.stderr
        f.p.send_signal(signal.SIGINT)
        assert f.p.wait(60) == 0, f.stderr()
        assert "fleet stopped: 4 processes reaped" in f.stderr()
    assert_all_gone(info)


def test_free_ports_a_first_id_and_sigterm(tmp_path):
    with fleet(tmp_path, "--vehicles", "1", "--first-id", "5", "--free-ports", "--speed", "3") as f:
        info = f.endpoints()
        (v,) = info["vehicles"]
        assert v["sysid"] == 5 and set(info["pids"]) == {"sim-5", "autopilot-5"}
        assert v["gcs_port"] != 14550 and v["api_port"] != 14544 and v["zenoh"] != "tcp/127.0.0.1:7451"
        assert v["mavproxy"] == f"mavproxy.py --master={v['pymavlink']}"  # one vehicle: no --target-system
        heartbeats(v["pymavlink"], {5})
        heartbeats(v["pymavlink_api"], {5})
        f.p.send_signal(signal.SIGTERM)
        assert f.p.wait(60) == 0, f.stderr()
    assert_all_gone(info)


def test_a_vehicle_process_that_dies_stops_the_fleet_with_exit_1(tmp_path):
    with fleet(tmp_path, "--vehicles", "2", "--free-ports", "--speed", "3") as f:
        info = f.endpoints()
        os.kill(info["pids"]["autopilot-2"], signal.SIGKILL)
        assert f.p.wait(60) == 1, f.stderr()
        assert "autopilot-2 exited" in f.stderr()
    assert_all_gone(info)


def test_usage_and_start_failures_have_their_exit_codes(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "sim", "sitl", "--vehicles", "0"], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and "--vehicles must be 1-244" in r.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle]\nmass = -1\n")
    r = subprocess.run(
        [sys.executable, "-m", "sim", "sitl", "--free-ports", "--json", "--scenario", str(bad)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 3, r.stderr[-2000:]
    assert r.stdout == "" and "did not start" in r.stderr and "mass" in r.stderr
    assert not [c for c in project_processes() if str(bad) in c]


@pytest.mark.parametrize("flag", ["--help"])
def test_help_names_the_exit_codes(flag):
    r = subprocess.run(
        [sys.executable, "-m", "sim", "sitl", flag], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0
    for text in ("14550", "14540", "Exit status", "SIGINT"):
        assert text in r.stdout, text

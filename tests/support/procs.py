"""Running the real processes in tests: free loopback ports, output captured to files, every child reaped."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import zenoh

from sim.stack import free_ports

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    """A free loopback TCP port (Zenoh endpoints)."""
    return free_ports(socket.SOCK_STREAM)[0]


def udp_port() -> int:
    """A free loopback UDP port (MAVLink links)."""
    return free_ports(socket.SOCK_DGRAM)[0]


def gcs(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m gcs ARGS``, output captured."""
    return subprocess.run(
        [sys.executable, "-m", "gcs", *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT
    )


class Proc:
    """A child process of the project with its output in files; ``stop()`` always reaps it."""

    def __init__(self, name: str, args: list[str], workdir: Path) -> None:
        self.name = name
        self.out_path = workdir / f"{name}.out"
        self._out = open(self.out_path, "w")
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.popen = subprocess.Popen(
            [sys.executable, *args], cwd=ROOT, stdout=self._out, stderr=subprocess.STDOUT, env=env
        )

    @property
    def pid(self) -> int:
        return self.popen.pid

    def output(self) -> str:
        self._out.flush()
        return self.out_path.read_text()

    def wait(self, timeout: float) -> int:
        return self.popen.wait(timeout)

    def signal(self, sig: int) -> None:
        if self.popen.poll() is None:
            os.kill(self.popen.pid, sig)

    def stop(self) -> None:
        if self.popen.poll() is None:
            try:
                os.kill(self.popen.pid, signal.SIGCONT)
                self.popen.terminate()
                self.popen.wait(5)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(5)
        self._out.close()


def sim_args(port: int, *extra: str, vehicle_id: int = 1) -> list[str]:
    return ["-m", "sim", "--vehicle-id", str(vehicle_id), "--listen", f"tcp/127.0.0.1:{port}", *extra]


def autopilot_args(port: int, *extra: str, vehicle_id: int = 1) -> list[str]:
    return ["-m", "autopilot", "--vehicle-id", str(vehicle_id), "--connect", f"tcp/127.0.0.1:{port}", *extra]


def listener_session(port: int) -> zenoh.Session:
    """A third Zenoh peer for a test to watch the link (loopback, no multicast)."""
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    return zenoh.open(c)


def wait_for(predicate, timeout: float, interval: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


def project_processes() -> list[str]:
    """Command lines of any `python -m sim|autopilot|gcs` still running (there must be none after a test)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        args = [a.decode(errors="replace") for a in cmd if a]
        if len(args) >= 3 and args[1] == "-m" and args[2] in ("sim", "autopilot", "gcs"):
            try:
                state = (d / "stat").read_text().split()[2]
            except OSError:
                continue
            if state != "Z":
                out.append(" ".join(args))
    return out

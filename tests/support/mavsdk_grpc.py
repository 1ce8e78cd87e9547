"""MAVSDK-Python's gRPC API (the registry's ``mavsdk-grpc``, imported as ``mavsdk_grpc``) against the vehicle.

The API is a thin gRPC client of the ``mavsdk_server`` binary bundled in the wheel. ``System()`` without an
address spawns that server itself on a fixed gRPC port (50051 unless given) and, when done, only ``kill()``s it
(an ``atexit`` hook, never a ``wait()``), so the process is left to the interpreter to reap. Here the server is a
child of the test instead: started with ``-p 0`` (it picks a free gRPC port and prints it), its output in a file,
``PR_SET_PDEATHSIG`` so it dies with the test process, stopped and reaped like the SITL processes
(``sim.stack.stop_process``); the client then connects with ``System(mavsdk_server_address=..., port=...)``, the
API's documented way to use a server started elsewhere.

``mavsdk_server`` binds its gRPC port on every interface (it has no option to pick one); every MAVLink endpoint
stays on loopback. It opens the gRPC port only once it has discovered a system on its MAVLink connection, so
:meth:`MavsdkServer.wait_grpc_port` also waits for the vehicle's first heartbeat.
"""

from __future__ import annotations

import importlib.resources
import re
import subprocess
import sys
import time
from pathlib import Path

from sim.stack import die_with_parent, stop_process

# The API's own defaults for the server's MAVLink ids (System(sysid=245, compid=190)), as a ground station.
SERVER_SYSID = 245
SERVER_COMPID = 190

_LISTENING = re.compile(r"Server set to listen on \S*:(\d+)")
_STARTED = re.compile(r"Server started")


def server_binary() -> Path:
    """The ``mavsdk_server`` executable the wheel ships (statically linked: it runs without network access)."""
    return Path(str(importlib.resources.files("mavsdk_grpc.bin") / "mavsdk_server"))


class MavsdkServer:
    """A ``mavsdk_server`` child process on ``mavlink_url`` (``udpin://127.0.0.1:PORT``); ``stop()`` reaps it."""

    def __init__(self, mavlink_url: str, log_path: Path) -> None:
        self.mavlink_url = mavlink_url
        self.log_path = log_path
        self._log = open(log_path, "w")
        self.popen = subprocess.Popen(
            [
                str(server_binary()),
                "-p",
                "0",
                "--sysid",
                str(SERVER_SYSID),
                "--compid",
                str(SERVER_COMPID),
                mavlink_url,
            ],
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=die_with_parent if sys.platform == "linux" else None,
        )
        self.grpc_port: int | None = None

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def wait_grpc_port(self, timeout: float) -> int:
        """The gRPC port once the server listens on it (it does after it has heard the vehicle)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            out = self.output()
            port = _LISTENING.search(out)
            if port and _STARTED.search(out):
                self.grpc_port = int(port.group(1))
                return self.grpc_port
            if self.popen.poll() is not None:
                raise RuntimeError(f"mavsdk_server exited with {self.popen.returncode}:\n{out[-2000:]}")
            time.sleep(0.05)
        raise TimeoutError(f"mavsdk_server did not open its gRPC port within {timeout:g} s:\n{self.output()[-2000:]}")

    def stop(self) -> int:
        """SIGTERM, SIGKILL after 5 s, and always reap; the exit status."""
        code = stop_process(self.popen, timeout=5.0)
        self._log.close()
        return code


async def close_grpc_channels() -> None:
    """Close every gRPC channel still open in this process (``System`` has no close of its own).

    An open channel whose server has gone keeps gRPC's threads busy reconnecting, and a later fork with a
    ``preexec_fn`` (every SITL process the tests start) then runs gRPC's at-fork handlers amid them: a child was
    seen to abort in gRPC's poller before it could exec."""
    import gc

    from grpc import aio

    for channel in [obj for obj in gc.get_objects() if isinstance(obj, aio.Channel)]:
        await channel.close()


def running_servers(mavlink_url: str) -> list[int]:
    """Pids of ``mavsdk_server`` processes on ``mavlink_url`` still running (there must be none after a test)."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            args = [a.decode(errors="replace") for a in (d / "cmdline").read_bytes().split(b"\0") if a]
            state = (d / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if args and Path(args[0]).name == "mavsdk_server" and mavlink_url in args and state != "Z":
            pids.append(int(d.name))
    return pids

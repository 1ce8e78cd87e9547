"""Start a whole SITL stack (simulator + autopilot per vehicle) on free loopback ports, wait until it is healthy,
and tear it down with nothing left behind. The Python API behind ``gcs fly --sitl`` and the pytest plugin.

    with SitlStack(vehicles_count=2, speed=3) as stack:
        url = stack.vehicles[0].gcs_url          # pymavlink: "udpin:127.0.0.1:PORT"
        sdk = stack.vehicles[0].mavsdk_url       # MAVSDK: "udpin://127.0.0.1:PORT" (the API link)

Each vehicle is two processes talking over Zenoh on ``tcp/127.0.0.1:<free port>``. The autopilot sends its
ground-station link to one free UDP port and its API link to another, like PX4 SITL's 14550 and 14540 but chosen
by the kernel (all of a stack's at once, so they are distinct) so that parallel stacks do not collide. A port
taken by someone else between that choice and the child's bind shows up as a process that fails to start.
Fixed ports (``gcs_port``, ``api_port``, ``zenoh_port``: PX4 SITL's 14550 and 14540 + id − 1 for ``python -m sim
sitl``) replace the free ones, and ``zenoh_router`` puts every process behind one Zenoh router as a client.
"Healthy" means what a ground station waits for before arming: a PX4 heartbeat, SYS_STATUS with the pre-arm
check passing, and a HOME_POSITION.
"""

from __future__ import annotations

import ctypes
import json
import logging
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from autopilot.common.scenario_file import DEFAULT_PROFILE, PROFILES, parse_wind

log = logging.getLogger(__name__)


class StackError(RuntimeError):
    """The stack did not start or become healthy; the message names the process and quotes its output."""


# Loaded here, in the parent: between fork and exec the child should only call, not load a library.
_LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform == "linux" else None
PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """PR_SET_PDEATHSIG: the child gets SIGTERM if its parent dies, even by SIGKILL, so it never lingers."""
    if _LIBC is not None:
        _LIBC.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def free_ports(*kinds: int) -> list[int]:
    """Distinct free loopback ports, one per socket kind given; all are held until all are chosen."""
    socks = [socket.socket(socket.AF_INET, kind) for kind in kinds]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def stop_process(p: subprocess.Popen, timeout: float = 5.0, sig: int = signal.SIGTERM) -> int:
    """Signal, wait, and kill if it will not go; always reaps."""
    return stop_processes([p], timeout, sig)[0]


def stop_processes(procs: list[subprocess.Popen], timeout: float, sig: int = signal.SIGTERM) -> list[int]:
    """Signal them all, then wait for them together (``timeout`` in all), killing whatever is left."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGCONT)
            p.send_signal(sig)
    deadline = time.monotonic() + timeout
    for p in procs:
        try:
            p.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            log.warning("pid %d did not stop within %.0f s: killing it", p.pid, timeout)
            p.kill()
            p.wait()
    return [p.returncode for p in procs]


@dataclass
class VehicleEndpoints:
    """Where one vehicle of a stack can be reached."""

    vehicle_id: int
    gcs_port: int
    api_port: int
    zenoh_endpoint: str  # the simulator's (or, through a router, the router's)

    @property
    def gcs_url(self) -> str:
        """pymavlink connection string of the ground-station link (MAVProxy, QGC, ``python -m gcs --url``)."""
        return f"udpin:127.0.0.1:{self.gcs_port}"

    @property
    def api_url(self) -> str:
        """pymavlink connection string of the API link."""
        return f"udpin:127.0.0.1:{self.api_port}"

    @property
    def mavsdk_url(self) -> str:
        """MAVSDK connection URL of the API link."""
        return f"udpin://127.0.0.1:{self.api_port}"


@dataclass
class SitlStack:
    """Simulator + autopilot for ``vehicles`` vehicles (ids 1…n, or ``first_id``…), lockstep unless ``realtime``.

    ``speed`` paces lockstep at that multiple of real time (ground software with wall-clock timeouts wants ≤ 5);
    ``duration`` is the simulated time after which the simulator ends the flight (None: never, it runs until
    stopped). ``shared_gcs_port`` sends every vehicle's ground-station link to one port (tell them apart by sysid,
    ``gcs --sysid``). ``out`` makes each simulator write its report (summary.json, log.npz, figure.png) there at
    the end, in ``vehicle-<id>/`` when there are several. Process output goes to ``log_dir`` (a temporary
    directory unless given).

    ``gcs_port`` sends every vehicle's ground-station link to that fixed port, ``api_port`` vehicle i's API link
    to ``api_port + i − 1``, and ``zenoh_port`` has vehicle i's simulator listen on ``tcp/127.0.0.1:<zenoh_port +
    i − 1>`` (i the vehicle id, as PX4 SITL numbers them); each left None is a free port. ``zenoh_router`` makes
    every simulator and autopilot a Zenoh client of that router only (``zenoh_config``: their JSON5 file, default
    one written to ``log_dir``; ``{role}`` and ``{id}`` in its name give each process its own, e.g.
    ``secure/{role}-{id}.json5`` for the files of sim.secure_link). ``monitor`` gives every autopilot a third link
    (NORMAL rates) to one private free port, ``monitor_url``, where :meth:`wait_healthy` listens, so the
    ground-station and API ports stay free for the user's clients.
    """

    vehicles_count: int = 1
    speed: float | None = 3.0
    realtime: bool = False
    scenario: str = "paper"
    duration: float | None = 3600.0
    controller: str | None = None
    feedback: str | None = None
    profile: str = DEFAULT_PROFILE  # the autopilots' --profile: px4 (PX4 SITL's envelope) or paper
    out: Path | None = None
    figure: bool = True
    log_dir: Path | None = None
    healthy_timeout: float = 60.0
    shared_gcs_port: bool = False  # every vehicle's GCS link to one port, as PX4 SITL fleets all use 14550
    autopilot_args: tuple[str, ...] = ()
    gcs_port: int | None = None  # fixed GCS port for every vehicle (PX4 SITL: 14550)
    api_port: int | None = None  # fixed API port of vehicle 1, then + 1 per vehicle (PX4 SITL: 14540)
    zenoh_port: int | None = None  # fixed Zenoh port of vehicle 1's simulator, then + 1 per vehicle
    payload_port: int | None = None  # vehicle 1 listens there for payloads, then + 1 per vehicle (PX4: 14280)
    zenoh_router: str | None = None  # every process a Zenoh client of this router, e.g. "tcp/127.0.0.1:7447"
    zenoh_config: Path | None = None  # the clients' Zenoh JSON5 with zenoh_router (default: written by the stack)
    monitor: bool = False  # a third link per autopilot to one private port (monitor_url); health is checked there
    first_id: int = 1  # vehicle ids first_id … first_id + vehicles_count − 1 (unique across a routed fleet)
    wind: str | None = None  # the simulators' --wind (N,E,D or SPEED/FROM)
    turbulence: str | None = None  # the simulators' --turbulence
    storage: bool = True  # each autopilot's --storage in log_dir/storage-<id>: PX4 SITL's rootfs (ULog, FTP)
    vehicles: list[VehicleEndpoints] = field(default_factory=list, init=False)
    monitor_port: int | None = field(default=None, init=False)
    _procs: list[tuple[str, subprocess.Popen]] = field(default_factory=list, init=False, repr=False)
    _tmp: tempfile.TemporaryDirectory | None = field(default=None, init=False, repr=False)
    _logs: list = field(default_factory=list, init=False, repr=False)

    def __enter__(self) -> SitlStack:
        try:
            self.start()
            self.wait_healthy()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- lifecycle ---------------------------------------------------------------------------------------------

    def check(self) -> None:
        """ValueError for options that cannot work (``start`` checks them first)."""
        if not 1 <= self.vehicles_count <= 244 or not 1 <= self.first_id <= 245 - self.vehicles_count:
            raise ValueError("vehicles must be 1-244, their ids (first_id + index) too")
        if self.speed is not None and not self.speed > 0:
            raise ValueError("speed must be positive")
        if self.profile not in PROFILES:
            raise ValueError(f"profile must be one of {PROFILES}, not {self.profile!r}")
        if self.wind is not None:
            parse_wind(self.wind)
        last = self.first_id + self.vehicles_count - 1
        for name, port in (("gcs_port", self.gcs_port), ("api_port", self.api_port), ("zenoh_port", self.zenoh_port)):
            if port is not None and not 1 <= port <= 65536 - (1 if name == "gcs_port" else last):
                raise ValueError(f"{name} {port}: the ports of vehicles {self.first_id}-{last} must lie within 1-65535")

    def start(self) -> None:
        self.check()
        self.vehicles.clear()
        if self.log_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="sitl-")
            self.log_dir = Path(self._tmp.name)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        n, last = self.vehicles_count, self.first_id + self.vehicles_count - 1
        if self.zenoh_router and self.zenoh_config is None:
            self.zenoh_config = self.log_dir / "zenoh-client.json5"
            self.zenoh_config.write_text(client_config() + "\n")
        n_gcs = 0 if self.gcs_port is not None else 1 if self.shared_gcs_port else n
        n_api = 0 if self.api_port is not None else n
        n_zenoh = 0 if self.zenoh_port is not None or self.zenoh_router else n
        udp = free_ports(*[socket.SOCK_DGRAM] * (n_gcs + n_api + self.monitor), *[socket.SOCK_STREAM] * n_zenoh)
        tcp = [udp.pop() for _ in range(n_zenoh)][::-1]
        gcs_ports = [self.gcs_port] * n if self.gcs_port is not None else udp[:1] * n if n_gcs == 1 else udp[:n]
        ids = range(self.first_id, last + 1)
        api_ports = [self.api_port + v - 1 for v in ids] if self.api_port is not None else udp[n_gcs : n_gcs + n]
        zenoh_ports = tcp or [(self.zenoh_port or 0) + v - 1 for v in ids]
        self.monitor_port = udp[-1] if self.monitor else None
        for i, vid in enumerate(ids):
            zenoh = self.zenoh_router or f"tcp/127.0.0.1:{zenoh_ports[i]}"
            ep = VehicleEndpoints(vid, gcs_ports[i], api_ports[i], zenoh)
            self.vehicles.append(ep)
            self._spawn(f"sim-{vid}", self._sim_command(ep))
            self._spawn(f"autopilot-{vid}", self._autopilot_command(ep))

    def _sim_command(self, ep: VehicleEndpoints) -> list[str]:
        duration = UNLIMITED_S if self.duration is None else self.duration
        cmd = [
            "-m",
            "sim",
            "--vehicle-id",
            str(ep.vehicle_id),
            "--scenario",
            self.scenario,
            *self._zenoh_flags(ep),
            "--duration",
            f"{duration:g}",
        ]
        if self.realtime:
            cmd.append("--realtime")
        if self.speed is not None:
            cmd += ["--speed", f"{self.speed:g}"]
        if self.out is not None:
            out = self.out if self.vehicles_count == 1 else self.out / f"vehicle-{ep.vehicle_id}"
            cmd += ["--out", str(out)]
        if not self.figure:
            cmd.append("--no-figure")
        if self.wind is not None:
            cmd += ["--wind", self.wind]
        if self.turbulence is not None:
            cmd += ["--turbulence", self.turbulence]
        cmd += self._shared_flags()
        return cmd

    def _autopilot_command(self, ep: VehicleEndpoints) -> list[str]:
        cmd = [
            "-m",
            "autopilot",
            "--vehicle-id",
            str(ep.vehicle_id),
            "--scenario",
            self.scenario,
            "--profile",
            self.profile,
            *self._zenoh_flags(ep, autopilot=True),
            "--exit-on-sim-loss",
            "--mavlink",
            f"gcs=udpout:127.0.0.1:{ep.gcs_port}",
            "--mavlink",
            f"api=udpout:127.0.0.1:{ep.api_port}",
        ]
        if self.monitor_port is not None:
            cmd += ["--mavlink", f"gcs=udpout:127.0.0.1:{self.monitor_port}"]
        if self.payload_port is not None:
            cmd += ["--mavlink", f"payload=udpin:127.0.0.1:{self.payload_port + ep.vehicle_id - 1}"]
        if self.realtime:
            cmd.append("--realtime")
        if self.storage and self.log_dir is not None:  # start() has made the log folder by then
            cmd += ["--storage", str(self.log_dir / f"storage-{ep.vehicle_id}")]
        return cmd + self._shared_flags() + list(self.autopilot_args)

    def _zenoh_flags(self, ep: VehicleEndpoints, autopilot: bool = False) -> list[str]:
        if self.zenoh_router:  # clients of the router, which they connect to: no direct link, nothing listens
            # a per-process file (secure link: each its own certificate) from a template such as "{role}-{id}.json5"
            cfg = str(self.zenoh_config).format(role="autopilot" if autopilot else "sim", id=ep.vehicle_id)
            return ["--zenoh-config", cfg, "--connect", self.zenoh_router]
        if autopilot:  # a peer listens on every interface unless told where: loopback only
            return ["--connect", ep.zenoh_endpoint, "--listen", "tcp/127.0.0.1:0"]
        return ["--listen", ep.zenoh_endpoint]

    def _shared_flags(self) -> list[str]:
        flags = []
        if self.controller:
            flags += ["--controller", self.controller]
        if self.feedback:
            flags += ["--feedback", self.feedback]
        return flags

    def _spawn(self, name: str, args: list[str]) -> None:
        assert self.log_dir is not None
        out = open(self.log_dir / f"{name}.log", "w")
        self._logs.append(out)
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        # A session of their own: Ctrl-C reaches only the caller, which then stops them in order.
        p = subprocess.Popen(
            [sys.executable, *args],
            stdout=out,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
            preexec_fn=die_with_parent if sys.platform == "linux" else None,
        )
        log.info("started %s (pid %d): %s", name, p.pid, " ".join(args))
        self._procs.append((name, p))

    def output(self, name: str) -> str:
        """What process ``name`` (``sim-1``, ``autopilot-1``, …) has printed so far."""
        assert self.log_dir is not None
        path = self.log_dir / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def check_alive(self) -> None:
        """StackError naming every process that has exited (a simulator follows its dead autopilot within the
        link lease, so the first to die is not always the first in the list), each with its last output."""
        dead = [(name, p) for name, p in self._procs if p.poll() is not None]
        reports = []
        for name, p in dead:
            tail = "\n".join(self.output(name).splitlines()[-15:])
            reports.append(f"{name} exited with status {p.returncode}:\n{tail}")
        if reports:
            raise StackError("\n".join(reports))

    def wait_healthy(self, timeout: float | None = None) -> None:
        """Block until every vehicle is armable with a home position (raises StackError after ``timeout``)."""
        deadline = time.monotonic() + (self.healthy_timeout if timeout is None else timeout)
        for ep in self.vehicles:
            wait_vehicle_healthy(self.monitor_url or ep.gcs_url, ep.vehicle_id, deadline, self.check_alive)

    @property
    def monitor_url(self) -> str | None:
        """pymavlink connection string of the private monitor link (every vehicle, by sysid), with ``monitor``."""
        return None if self.monitor_port is None else f"udpin:127.0.0.1:{self.monitor_port}"

    def close(self) -> dict[str, int]:
        """Stop every process (simulators first, so they write their reports) and reap them; their exit codes.

        A second Ctrl-C while this runs is held back until everything is reaped."""
        codes: dict[str, int] = {}
        main_thread = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main_thread else None
        try:
            sims = [(n, p) for n, p in self._procs if n.startswith("sim")]
            others = [(n, p) for n, p in self._procs if not n.startswith("sim")]
            # a simulator writes summary, log and figure after SIGTERM (summarises hours of a session without an
            # end, about 1.3 s per simulated quarter hour): give it time on a busy machine
            slow = self.out is not None or self.duration is None
            for group, timeout in ((sims, 60.0 if slow else 10.0), (others, 10.0)):
                for (name, _), code in zip(group, stop_processes([p for _, p in group], timeout)):
                    codes[name] = code
        finally:
            if main_thread:
                signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
        self._procs.clear()
        for f in self._logs:
            f.close()
        self._logs.clear()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
        return codes

    @property
    def pids(self) -> list[int]:
        return [p.pid for _, p in self._procs]

    @property
    def processes(self) -> dict[str, subprocess.Popen]:
        """The running processes by name (``sim-1``, ``autopilot-1``, …)."""
        return dict(self._procs)


UNLIMITED_S = 1e9  # simulated seconds given as the duration of a stack without an end (32 years)


def client_config(lease_ms: int = 1000) -> str:
    """Zenoh JSON5 of a simulator or autopilot that reaches its peer only through a router (``--connect`` adds the
    router): client mode, no scouting, and the loopback defaults' 1 s lease (docs/architecture.md §6)."""
    return json.dumps(
        {
            "mode": "client",
            "scouting": {"multicast": {"enabled": False}},
            "transport": {
                "unicast": {"open_timeout": lease_ms, "accept_timeout": lease_ms},
                "link": {"tx": {"lease": lease_ms, "keep_alive": 4}},
            },
        }
    )


def wait_vehicle_healthy(url: str, sysid: int, deadline: float, check=lambda: None) -> None:
    """Listen on ``url`` until vehicle ``sysid`` is armable (SYS_STATUS pre-arm bit) and has sent HOME_POSITION."""
    from autopilot.common import vehicle_status
    from autopilot.common.mavlink_dialect import mavutil

    m = mavutil.mavlink
    conn = mavutil.mavlink_connection(url, source_system=254, source_component=m.MAV_COMP_ID_MISSIONPLANNER)
    seen: set[str] = set()
    try:
        while time.monotonic() < deadline:
            check()
            msg = conn.recv_match(type=["HEARTBEAT", "SYS_STATUS", "HOME_POSITION"], blocking=True, timeout=0.2)
            if msg is None or msg.get_srcSystem() != sysid:
                continue
            kind = msg.get_type()
            if vehicle_status.autopilot_heartbeat(msg) is not None:
                seen.add(kind)
                if "HOME_POSITION" not in seen:
                    conn.mav.command_long_send(sysid, 1, m.MAV_CMD_GET_HOME_POSITION, 0, *([0.0] * 7))
            elif vehicle_status.armable(msg) or kind == "HOME_POSITION":
                seen.add(kind)
            if len(seen) == 3:
                return
    finally:
        conn.close()
    raise StackError(f"vehicle {sysid} was not healthy on {url} in time (seen: {', '.join(sorted(seen)) or 'nothing'})")

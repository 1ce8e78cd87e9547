"""End to end: the simulator link through a router with TLS (mutual authentication, one certificate per process)
and access control (sim.secure_link), all real processes on loopback; the intruder is a Zenoh client with
scouting off, so the router is its only way to the vehicle."""

from __future__ import annotations

import json
import queue
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from autopilot.common.simlink import keys
from autopilot.common.simlink.messages import ActuatorControls, decode, encode
from sim.router import open_router
from sim.secure_link import client_config, make_ca, make_certificate, router_config, write_setup
from sim.stack import SitlStack
from tests.support.procs import free_port, wait_for

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")


@pytest.fixture(scope="module")
def secure(tmp_path_factory) -> tuple[Path, int]:
    """A fleet of two vehicles' certificates and configurations, the router on a free loopback port."""
    out = tmp_path_factory.mktemp("secure")
    port = free_port()
    write_setup(out, [1, 2], "127.0.0.1", port, listen=f"tls/127.0.0.1:{port}")
    make_ca(out, "rogue-ca", "rogue")  # a certificate with a trusted name, from a CA the router does not trust
    make_certificate(out, "rogue-autopilot-1", ca="rogue-ca")
    return out, port


def _session(cfg: dict) -> zenoh.Session:
    return zenoh.open(zenoh.Config.from_json5(json.dumps(cfg)))


def _start_router(procs, config: Path, name: str = "router"):
    router = procs.start(name, ["-m", "sim.router", "--zenoh-config", str(config), "--log-denials"])
    assert wait_for(lambda: "Zenoh router" in router.output(), 20), router.output()
    return router


def _fly(procs, out: Path, port: int, name: str) -> dict[str, np.ndarray]:
    """Vehicle 1's paper flight, 4 s, lockstep, each process with its own certificate; the simulator's log."""
    ep = f"tls/127.0.0.1:{port}"
    report = procs.workdir / f"report-{name}"
    ap = procs.start(
        f"{name}-autopilot",
        [
            "-m",
            "autopilot",
            "--vehicle-id",
            "1",
            "--zenoh-config",
            str(out / "autopilot-1.json5"),
            "--connect",
            ep,
            "--auto-start",
            "--exit-on-sim-loss",
            "--profile",
            "paper",
            "--no-mavlink",
        ],
    )
    sim = procs.start(
        f"{name}-sim",
        [
            "-m",
            "sim",
            "--vehicle-id",
            "1",
            "--zenoh-config",
            str(out / "sim-1.json5"),
            "--connect",
            ep,
            "--duration",
            "4",
            "--out",
            str(report),
            "--no-figure",
            "--json",
        ],
    )
    sim.wait(120)
    ap.wait(20)
    summary = json.loads((report / "summary.json").read_text())
    assert summary["link"]["steps"] == 400, sim.output() + ap.output()
    with np.load(report / "log.npz") as f:
        return {k: f[k] for k in f.files}


class Intruder:
    """Vehicle 2's autopilot (a valid certificate of the fleet) flying vehicle 1 instead: full-throttle answers on
    vehicle 1's motor key, to every HIL_SENSOR of vehicle 1 it hears (racing the real autopilot) and, blind, to
    every step of the first 4 s over and over; and a subscription to all of vehicle 1's keys."""

    def __init__(self, cfg: dict) -> None:
        self.session = _session(cfg)
        self.heard: list[str] = []
        self.sent = 0
        self._heard_imu: queue.SimpleQueue[int] = queue.SimpleQueue()
        self.pub = self.session.declare_publisher(keys.key(1, keys.ACTUATORS), express=True)
        self.session.declare_subscriber("vehicle/1/**", self._on_sample, allowed_origin=zenoh.Locality.REMOTE)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _answer(self, t_us: int) -> None:
        self.pub.put(encode(ActuatorControls(t_us, (1.0, 1.0, 1.0, 1.0), True), self.sent, 1))
        self.sent += 1

    def _on_sample(self, s: zenoh.Sample) -> None:
        self.heard.append(str(s.key_expr))
        if str(s.key_expr).endswith(keys.SENSORS_IMU):
            self._heard_imu.put(decode(s.payload.to_bytes()).time_usec)  # answered from our thread, not Zenoh's

    def _run(self) -> None:
        k = 0
        while not self._stop.is_set():
            try:
                self._answer(self._heard_imu.get(timeout=0.0005))
            except queue.Empty:
                self._answer(10_000 * (k % 400))
                k += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.session.close()


def test_sessions_without_the_fleets_credentials_are_refused(procs, secure):
    out, port = secure
    _start_router(procs, out / "router.json5")
    ep = f"tls/127.0.0.1:{port}"
    good = client_config(out, "autopilot-1", ep)
    no_cert = json.loads(json.dumps(good))
    tls = no_cert["transport"]["link"]["tls"]
    del tls["connect_private_key"], tls["connect_certificate"]
    tls["enable_mtls"] = False
    plain = {
        "mode": "client",
        "connect": {"endpoints": [f"tcp/127.0.0.1:{port}"]},
        "scouting": {"multicast": {"enabled": False}},
    }
    rogue = client_config(out, "rogue-autopilot-1", ep)
    for label, cfg in (("no certificate", no_cert), ("plain TCP", plain), ("a certificate of another CA", rogue)):
        with pytest.raises(zenoh.ZError):
            _session(cfg).close()
            pytest.fail(f"{label}: connected")
    _session(good).close()  # the same router takes the fleet's own certificate


def test_a_wrong_password_is_refused(procs, tmp_path):
    port = free_port()
    written = write_setup(tmp_path, [1], "127.0.0.1", port, listen=f"tls/127.0.0.1:{port}", users=True)
    _start_router(procs, written["router"])
    cfg = json.loads(written["sim-1"].read_text())
    _session(cfg).close()
    cfg["transport"]["auth"]["usrpwd"]["password"] = "not-the-password"
    with pytest.raises(zenoh.ZError):
        _session(cfg).close()


def test_another_vehicles_autopilot_cannot_fly_or_watch_vehicle_1(procs, secure, tmp_path):
    out, port = secure
    ep = f"tls/127.0.0.1:{port}"
    router = _start_router(procs, out / "router.json5")
    reference = _fly(procs, out, port, "reference")
    intruder = Intruder(client_config(out, "autopilot-2", ep))
    try:
        attacked = _fly(procs, out, port, "attacked")
    finally:
        intruder.close()
    assert intruder.sent > 500  # every 0.5 ms through the flight
    for k in reference:
        assert np.array_equal(reference[k], attacked[k], equal_nan=True), k  # not one bit of the flight changed
    assert intruder.heard == []  # and nothing of vehicle 1 reached it
    time.sleep(0.2)
    log = router.output()
    assert (
        "CertCommonName(autopilot-2)" in log and "is unauthorized to Put (ingress) on vehicle/1/actuators/motors" in log
    )
    assert "Msg intercepted!" in log
    router.stop()

    # the same attack against the same TLS router without its access control: the flight is someone else's
    open_cfg = router_config(out, ep, [1, 2])
    del open_cfg["access_control"]
    (tmp_path / "open-router.json5").write_text(json.dumps(open_cfg))
    _start_router(procs, tmp_path / "open-router.json5", "open-router")
    intruder = Intruder(client_config(out, "autopilot-2", ep))
    try:
        hijacked = _fly(procs, out, port, "hijacked")
        assert wait_for(lambda: intruder.heard, 5)
    finally:
        intruder.close()
    assert not np.array_equal(reference["position"], hijacked["position"])


def test_a_stack_flies_behind_a_secure_router(secure, tmp_path):
    """``python -m sim sitl --router tls/… --zenoh-config 'DIR/{role}-{id}.json5'``: each process its own file."""
    out, port = secure
    router = open_router(config_file=out / "router.json5")
    try:
        with SitlStack(
            speed=3,
            zenoh_router=f"tls/127.0.0.1:{port}",
            zenoh_config=out / "{role}-{id}.json5",
            log_dir=tmp_path,
            healthy_timeout=60,
        ) as stack:
            assert stack.processes  # every vehicle armable with a home: the link works through the router
            stack.check_alive()
    finally:
        router.close()

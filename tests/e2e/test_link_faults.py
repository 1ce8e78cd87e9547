"""End to end: link faults between a simulator and its autopilot that reach each other only through a Zenoh router,
all real processes on loopback. Lockstep: the router killed and started again mid-flight. Real time: 20 ± 5 ms
added each way by a fault-injecting proxy (tests/support/fault_proxy.py), and blackouts of 0.5 s and 3 s."""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import numpy as np
import pytest
import zenoh

from tests.support.fault_proxy import DOWN, UP, FaultProxy
from tests.support.procs import ROOT, free_port, udp_port, wait_for

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

EXAMPLES = ROOT / "examples" / "zenoh"


class Watch:
    """The two processes' live status, as a third client of the router sees it (not through the proxy)."""

    def __init__(self, port: int) -> None:
        c = zenoh.Config()
        c.insert_json5("mode", '"client"')
        c.insert_json5("scouting/multicast/enabled", "false")
        c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
        self.session = zenoh.open(c)
        self.status: dict[str, dict] = {"sim": {}, "autopilot": {}}
        for who in self.status:
            self.session.declare_subscriber(f"vehicle/1/status/{who}", self._on(who))

    def _on(self, who: str):
        return lambda s: self.status[who].update(json.loads(s.payload.to_bytes()))

    def ap(self, key: str, default=None):
        return self.status["autopilot"].get(key, default)

    def close(self) -> None:
        self.session.close()


def _router(procs, port: int, name: str = "router"):
    router = procs.start(name, ["-m", "sim.router", "--listen", f"tcp/127.0.0.1:{port}"])
    assert wait_for(lambda: "Zenoh router" in router.output(), 20), router.output()
    return router


def _lockstep_flight(procs, port: int, name: str, autopilot_endpoint: str | None = None):
    """Vehicle 1's paper flight for 8 s of simulated time at 2× real time, both processes clients of the router
    (the autopilot at ``autopilot_endpoint`` if given: a proxy in front of it)."""
    connect = ["--connect", f"tcp/127.0.0.1:{port}"]
    report = procs.workdir / f"report-{name}"
    ap_connect = ["--connect", autopilot_endpoint] if autopilot_endpoint else connect
    ap_args = [
        "--zenoh-config",
        str(EXAMPLES / "autopilot-client.json5"),
        *ap_connect,
        "--auto-start",
        "--exit-on-sim-loss",
        "--profile",
        "paper",
        "--no-mavlink",
    ]
    sim_args = [
        "--zenoh-config",
        str(EXAMPLES / "sim-client.json5"),
        *connect,
        "--duration",
        "8",
        "--speed",
        "2",
        "--out",
        str(report),
        "--no-figure",
        "--json",
    ]
    ap = procs.start(f"{name}-autopilot", ["-m", "autopilot", *ap_args])
    sim = procs.start(f"{name}-sim", ["-m", "sim", *sim_args])
    return sim, ap, report


def _result(sim, ap, report):
    sim.wait(120)
    assert ap.wait(20) == 3, ap.output()  # it saw the simulator leave at the end, and exited as asked
    summary = json.loads((report / "summary.json").read_text())
    with np.load(report / "log.npz") as f:
        return summary, {k: f[k] for k in f.files}


def test_lockstep_flight_survives_a_router_restart_unchanged(procs):
    port = free_port()
    router = _router(procs, port)
    ref_summary, reference = _result(*_lockstep_flight(procs, port, "reference"))
    assert ref_summary["link"]["steps"] == 800 and ref_summary["link"]["resent_steps"] == 0

    watch = Watch(port)
    sim, ap, report = _lockstep_flight(procs, port, "restart")
    try:
        assert wait_for(lambda: (watch.status["sim"].get("sim_time_s") or 0) > 2.0, 60), sim.output()
    finally:
        watch.close()
    router.signal(signal.SIGKILL)
    router.wait(10)
    time.sleep(0.5)
    assert sim.popen.poll() is None and ap.popen.poll() is None  # both wait for the link
    router = _router(procs, port, "router-again")
    summary, log = _result(sim, ap, report)

    assert summary["link"]["steps"] == 800, sim.output()
    events = [e["event"] for e in summary["link"]["events"]]
    assert "autopilot_lost" in events and "autopilot_up" in events[events.index("autopilot_lost") :], events
    for k in reference:  # nothing lost, nothing doubled: the very same flight
        assert np.array_equal(reference[k], log[k], equal_nan=True), k
    assert "simulator_link_lost" in ap.output() and "simulator_link_restored" in ap.output(), ap.output()
    outage = ap.output().split("simulator_link_lost", 1)[1].split("simulator_link_restored")[0]
    assert "simulator_lost {" not in outage  # no failsafe while simulated time stood still
    router.stop()
    assert router.popen.returncode == 0


class Gcs:
    """The ground station's side: every STATUSTEXT the autopilot sends, read on a thread."""

    def __init__(self) -> None:
        self.port = udp_port()
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.port}", source_system=255)
        self.texts: list[tuple[int, str]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self.conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.2)
            if msg is not None:
                self.texts.append((msg.severity, msg.text))

    def said(self, fragment: str) -> list[int]:
        return [sev for sev, text in self.texts if fragment in text]

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.conn.close()


def _realtime_flight(procs, router_port: int, proxy: FaultProxy, gcs_port: int, duration: float, name: str = "rt"):
    """Vehicle 1's paper flight in real time; the autopilot reaches the router only through ``proxy``."""
    report = procs.workdir / f"report-{name}"
    ap_args = [
        "--zenoh-config",
        str(EXAMPLES / "autopilot-client.json5"),
        "--connect",
        proxy.endpoint,
        "--realtime",
        "--auto-start",
        "--profile",
        "paper",
        "--mavlink",
        f"gcs=udpout:127.0.0.1:{gcs_port}",
    ]
    sim_args = [
        "--zenoh-config",
        str(EXAMPLES / "sim-client.json5"),
        "--connect",
        f"tcp/127.0.0.1:{router_port}",
        "--realtime",
        "--duration",
        str(duration),
        "--out",
        str(report),
        "--no-figure",
        "--json",
    ]
    ap = procs.start(f"{name}-autopilot", ["-m", "autopilot", *ap_args])
    sim = procs.start(f"{name}-sim", ["-m", "sim", *sim_args])
    return sim, ap, report


def test_realtime_mission_completes_with_20_ms_each_way(procs):
    port = free_port()
    _router(procs, port)
    watch, gcs = Watch(port), Gcs()
    try:
        with FaultProxy(f"127.0.0.1:{port}", delay=0.020, jitter=0.005, seed=3) as proxy:
            sim, ap, report = _realtime_flight(procs, port, proxy, gcs.port, 32.0)
            assert wait_for(lambda: (watch.ap("loop") or {}).get("sensor_to_actuator_latency_ms"), 30), ap.output()
            assert wait_for(lambda: watch.status["sim"].get("sensor_to_actuator_ms"), 10), sim.output()
            sim.wait(60)
            live_ap, live_sim = dict(watch.status["autopilot"]), dict(watch.status["sim"])
            assert ap.popen.poll() is None  # still up, waiting for a simulator
            assert proxy.stats.bytes[UP] > 0 and proxy.stats.bytes[DOWN] > 0
    finally:
        watch.close()
        gcs.close()
    summary = json.loads((report / "summary.json").read_text())
    assert summary["all_waypoints_reached"], summary
    # the live status reports what the link costs: the share of periods without a fresh sample, and the latency
    loop = live_ap["loop"]
    assert 0.0 <= loop["stale_share"] < 1.0
    assert loop["sensor_to_actuator_latency_ms"]["p50"] >= 15.0  # a sample is at least 15 ms old when acted on
    assert live_sim["sensor_to_actuator_ms"]["p50"] >= 30.0  # the round trip crosses the proxy twice
    assert summary["link"]["sensor_to_actuator_ms"]["p50"] >= 30.0


@pytest.mark.parametrize("blackout", [0.5, 3.0])
def test_realtime_blackout_is_survived(procs, blackout):
    port = free_port()
    _router(procs, port)
    watch, gcs = Watch(port), Gcs()
    try:
        with FaultProxy(f"127.0.0.1:{port}") as proxy:
            sim, ap, report = _realtime_flight(procs, port, proxy, gcs.port, 16.0, f"blackout-{blackout}")
            assert wait_for(lambda: (watch.status["sim"].get("sim_time_s") or 0) > 6.0, 40), sim.output()
            proxy.blackout(blackout)
            time.sleep(blackout)
            steps = watch.ap("steps", 0)
            # the link comes back by itself: the autopilot controls again, the simulator gets its commands
            assert wait_for(lambda: watch.ap("steps", 0) > steps + 100, 15), ap.output()
            assert wait_for(lambda: watch.status["sim"].get("motors") == "commanded", 10), sim.output()
            assert sim.popen.poll() is None and ap.popen.poll() is None
            told = list(gcs.texts)  # before the flight's end, when the simulator leaves for good
            sim.wait(40)
    finally:
        watch.close()
        gcs.close()
    summary = json.loads((report / "summary.json").read_text())
    events = [e["event"] for e in summary["link"]["events"]]
    assert summary["link"]["outcome"] == "completed"
    said = lambda fragment: [sev for sev, text in told if fragment in text]  # noqa: E731
    assert said("no sensor data") == [4]  # WARNING, once
    assert said("sensor data back") == [6]  # INFO
    if blackout < 1.0:  # within the 1 s lease: the last command is held throughout, nobody loses anybody
        assert not {"autopilot_lost", "motors_cut"} & set(events) and not said("simulator link lost"), events
    else:  # past the lease: the simulator cuts the motors, the autopilot's failsafe stops them, the GCS is told
        back = len(events) - 1 - events[::-1].index("autopilot_up")
        assert "autopilot_lost" in events[:back] and "motors_cut" in events[:back], events
        cut = next(e for e in summary["link"]["events"] if e["event"] == "motors_cut")
        assert cut["silent_for_s"] >= 1.0
        assert said("simulator link lost") == [2]  # CRITICAL
        assert "motor_commands_resumed" in events


def test_processes_started_before_their_router_wait_for_it(procs):
    port = free_port()
    sim, ap, report = _lockstep_flight(procs, port, "early")
    assert wait_for(lambda: "no router yet" in sim.output() and "no router yet" in ap.output(), 30), sim.output()
    _router(procs, port)
    summary, _ = _result(sim, ap, report)
    assert summary["link"]["steps"] == 800


def test_lockstep_flight_survives_its_link_reset_unchanged(procs):
    """The autopilot's connection to the router torn down with a TCP reset mid-flight, and refused for a second:
    it reconnects by itself and the flight is the same as without."""
    port = free_port()
    _router(procs, port)
    with FaultProxy(f"127.0.0.1:{port}") as proxy:
        _, reference = _result(*_lockstep_flight(procs, port, "reference", autopilot_endpoint=proxy.endpoint))
        watch = Watch(port)
        sim, ap, report = _lockstep_flight(procs, port, "reset", autopilot_endpoint=proxy.endpoint)
        try:
            assert wait_for(lambda: (watch.status["sim"].get("sim_time_s") or 0) > 2.0, 60), sim.output()
        finally:
            watch.close()
        proxy.refuse = True
        proxy.reset()
        time.sleep(1.0)
        proxy.refuse = False
        summary, log = _result(sim, ap, report)
        assert proxy.stats.resets >= 1 and proxy.stats.refused >= 1 and proxy.stats.connections >= 3
    assert summary["link"]["steps"] == 800, sim.output()
    for k in reference:
        assert np.array_equal(reference[k], log[k], equal_nan=True), k

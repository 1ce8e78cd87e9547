"""End to end: link faults between a simulator and its autopilot that reach each other only through a Zenoh router,
all real processes on loopback. Lockstep: the router killed and started again mid-flight. Real time: 20 ± 5 ms
added each way by a fault-injecting proxy (tests/support/fault_proxy.py), and blackouts of 0.5 s and 3 s."""

from __future__ import annotations

import json
import signal
import time

import numpy as np

from tests.support.procs import ROOT, free_port, wait_for

EXAMPLES = ROOT / "examples" / "zenoh"


def _router(procs, port: int, name: str = "router"):
    router = procs.start(name, ["-m", "sim.router", "--listen", f"tcp/127.0.0.1:{port}"])
    assert wait_for(lambda: "Zenoh router" in router.output(), 20), router.output()
    return router


def _lockstep_flight(procs, port: int, name: str, *sim_extra: str):
    """Vehicle 1's paper flight for 8 s of simulated time at 2× real time, both processes clients of the router."""
    connect = ["--connect", f"tcp/127.0.0.1:{port}"]
    report = procs.workdir / f"report-{name}"
    ap_args = ["--zenoh-config", str(EXAMPLES / "autopilot-client.json5"), *connect, "--auto-start",
               "--exit-on-sim-loss", "--profile", "paper", "--no-mavlink"]  # fmt: skip
    sim_args = ["--zenoh-config", str(EXAMPLES / "sim-client.json5"), *connect, "--duration", "8", "--speed", "2",
                "--out", str(report), "--no-figure", "--json", *sim_extra]  # fmt: skip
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

    sim, ap, report = _lockstep_flight(procs, port, "restart")
    time.sleep(1.5)  # about 3 s of the 8 s flown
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

"""Faults on the simulator link, with the real processes: each side killed or frozen mid-flight, and signals.

Bounds are generous (≤ 5 s) because CI machines are small and noisy; the 0.5 s detection and 2 s shutdown targets
are benchmark figures (tests/bench/bench_link.py).
"""

import json
import signal
import time

import numpy as np
import pytest

from tests.support.procs import autopilot_args, free_port, listener_session, sim_args, wait_for


class StatusWatch:
    """Follows vehicle/1/status/sim from a third Zenoh peer."""

    def __init__(self, port: int, key: str = "vehicle/1/status/sim") -> None:
        self.session = listener_session(port)
        self.latest: dict = {}
        self.session.declare_subscriber(key, self._on)

    def _on(self, sample) -> None:
        self.latest = json.loads(sample.payload.to_bytes())

    def sim_time(self) -> float:
        return self.latest.get("sim_time_s") or 0.0

    def close(self) -> None:
        self.session.close()


@pytest.fixture
def link(procs):
    port = free_port()
    watches = []

    def start(sim_extra=(), ap_extra=(), spawn_ap=True):
        out = procs.workdir / "report"
        sim = procs.start("sim", sim_args(port, "--out", str(out), "--no-figure", "--json", *sim_extra))
        ap = procs.start("autopilot", autopilot_args(port, "--auto-start", *ap_extra)) if spawn_ap else None
        w = StatusWatch(port)
        watches.append(w)
        return sim, ap, w, out

    yield start
    for w in watches:
        w.close()


def _summary(out):
    return json.loads((out / "summary.json").read_text())


def _events(summary):
    return [e["event"] for e in summary["link"]["events"]]


def test_autopilot_killed_mid_flight_in_lockstep(link):
    sim, ap, watch, out = link(sim_extra=("--speed", "2"))
    assert wait_for(lambda: watch.sim_time() > 2.0, 30), sim.output()
    ap.signal(signal.SIGKILL)
    t_kill = time.monotonic()
    assert sim.wait(10) == 3
    assert time.monotonic() - t_kill < 5.0
    s = _summary(out)
    ev = _events(s)
    assert ev.index("autopilot_lost") < ev.index("lockstep_stopped")
    assert s["link"]["outcome"] == "autopilot lost"
    with np.load(out / "log.npz") as log:
        # every integrated step was answered by the autopilot: no step ran on made-up (zero) commands
        assert log["t"][-1] > 2.0
        assert np.all(np.isfinite(log["Ka"])) and np.all(log["motor_cmd"][-50:] > 0.3)
    assert "autopilot_lost" in sim.output()


def test_autopilot_frozen_mid_flight_in_lockstep(link):
    sim, ap, watch, out = link(sim_extra=("--speed", "2"))
    assert wait_for(lambda: watch.sim_time() > 2.0, 30), sim.output()
    ap.signal(signal.SIGSTOP)
    t_stop = time.monotonic()
    assert sim.wait(10) == 3
    assert time.monotonic() - t_stop < 5.0  # the 1 s link lease notices the hang
    assert _summary(out)["link"]["outcome"] == "autopilot lost"
    ap.signal(signal.SIGCONT)


def test_simulator_killed_mid_flight(link):
    sim, ap, watch, out = link(sim_extra=("--speed", "2"), ap_extra=("--exit-on-sim-loss",))
    assert wait_for(lambda: watch.sim_time() > 2.0, 30), sim.output()
    sim.signal(signal.SIGKILL)
    t_kill = time.monotonic()
    assert ap.wait(10) == 3
    assert time.monotonic() - t_kill < 5.0
    text = ap.output()
    assert "simulator_lost" in text and "failsafe" in text


def test_simulator_frozen_autopilot_enters_failsafe_and_keeps_running(link):
    sim, ap, watch, out = link(sim_extra=("--speed", "2"))
    assert wait_for(lambda: watch.sim_time() > 2.0, 30), sim.output()
    sim.signal(signal.SIGSTOP)
    assert wait_for(lambda: "simulator_lost" in ap.output(), 5.0), ap.output()
    assert ap.popen.poll() is None  # still up, in failsafe, waiting
    ap.signal(signal.SIGTERM)
    assert ap.wait(5) == 128 + signal.SIGTERM
    sim.signal(signal.SIGCONT)


def test_realtime_autopilot_loss_holds_then_cuts_motors_and_the_vehicle_falls(link):
    sim, ap, watch, out = link(sim_extra=("--realtime", "--duration", "7"), ap_extra=("--realtime",))
    assert wait_for(lambda: watch.sim_time() > 3.0, 30), sim.output()
    ap.signal(signal.SIGKILL)
    assert sim.wait(15) == 1  # the run completes on the wall clock; the mission does not
    s = _summary(out)
    ev = _events(s)
    assert ev.index("autopilot_lost") < ev.index("motors_cut")
    cut = next(e for e in s["link"]["events"] if e["event"] == "motors_cut")
    assert 0.4 <= cut["silent_for_s"] < 2.0  # held the last command for the timeout first
    with np.load(out / "log.npz") as log:
        t, z = log["t"], -log["position"][:, 2]
        after = t > cut["sim_time_s"] + 0.05
        assert np.all(log["motor_cmd"][after] == 0.0)
        assert z[-1] < 0.01  # it fell to the ground
        assert np.max(z[t < cut["sim_time_s"]]) > 0.5  # from flight


def test_sigint_stops_the_launcher_and_its_autopilot_cleanly(link, procs):
    sim, _, watch, out = link(sim_extra=("--speed", "1", "--spawn-autopilot"), spawn_ap=False)
    assert wait_for(lambda: watch.sim_time() > 1.0, 30), sim.output()
    sim.signal(signal.SIGINT)
    t = time.monotonic()
    assert sim.wait(10) == 128 + signal.SIGINT
    assert time.monotonic() - t < 5.0
    s = _summary(out)  # the report was still written
    assert s["link"]["outcome"] == "interrupted" and s["sim_seconds"] > 1.0
    # the fixture then checks that the spawned autopilot is gone too


def test_sigterm_stops_a_waiting_autopilot(procs):
    ap = procs.start("autopilot", autopilot_args(free_port(), "--auto-start"))
    time.sleep(1.5)
    ap.signal(signal.SIGTERM)
    assert ap.wait(5) == 128 + signal.SIGTERM

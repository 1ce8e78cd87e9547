"""Simulator and autopilot as two processes over real Zenoh on loopback (lockstep): same flight as in-process."""

import json

import numpy as np
import pytest

from sim.summary import quat_angle
from tests.support.helpers import paper_flight
from tests.support.procs import autopilot_args, free_port, sim_args


def _fly_two_process(procs, *extra, spawn=True, name="sim"):
    port = free_port()
    out = procs.workdir / f"report-{name}"
    args = sim_args(port, "--out", str(out), "--no-figure", "--json", *extra)
    if spawn:
        sim = procs.start(name, [*args, "--spawn-autopilot"])
    else:
        # the paper's flight, as the simulator's own --spawn-autopilot flies it
        ap = procs.start(f"{name}-autopilot", autopilot_args(port, "--auto-start", "--exit-on-sim-loss",
                                                             "--profile", "paper"))  # fmt: skip
        sim = procs.start(name, args)
    code = sim.wait(120)
    if not spawn:
        assert ap.wait(10) == 3  # it noticed the simulator leave and exited as asked
    summary = json.loads((out / "summary.json").read_text())
    with np.load(out / "log.npz") as f:
        log = {k: f[k] for k in f.files}
    return code, summary, log, sim.output()


def test_two_process_flight_matches_the_in_process_run(procs):
    code, summary, log, output = _fly_two_process(procs)
    assert code == 0, output
    assert summary["link"]["outcome"] == "completed" and summary["link"]["steps"] == 3000
    assert summary["all_waypoints_reached"]
    ref = paper_flight().log
    assert log["position"].shape == ref["position"].shape
    assert np.max(np.abs(log["position"] - ref["position"])) < 1e-3  # 1 mm throughout
    assert np.degrees(np.max(quat_angle(log["q"], ref["q"]))) < 0.1  # 0.1° throughout
    # the controller state travelled on its own key at every step
    assert np.all(np.isfinite(log["Ka"])) and np.allclose(log["Ka"], ref["Ka"], rtol=0, atol=1e-6)
    # and more than close: the in-process loop (payloads without framing) logs the same bits in every array
    assert [k for k in ref if not np.array_equal(log[k], ref[k], equal_nan=True)] == []


def test_two_runs_with_the_same_seed_are_identical(procs):
    a = _fly_two_process(procs, "--duration", "6", name="a")
    b = _fly_two_process(procs, "--duration", "6", spawn=False, name="b")
    assert a[0] == b[0] == 1  # 6 s is too short for the whole mission: "not completed", yet a clean run
    for key in a[2]:
        assert np.array_equal(a[2][key], b[2][key], equal_nan=True), key


@pytest.mark.parametrize("controller", ["pd"])
def test_controller_choice_reaches_the_autopilot(procs, controller):
    code, summary, log, output = _fly_two_process(procs, "--controller", controller, "--duration", "5")
    assert summary["controller"] == controller
    assert np.all(np.isnan(log["Ka"]))  # the PD baseline has no adaptive gain


def test_estimated_feedback_flies_the_paper_mission(procs):
    code, summary, log, output = _fly_two_process(procs, "--feedback", "estimated")
    assert code == 0, output
    assert summary["all_waypoints_reached"]  # judged on truth (the simulator's log)
    t = log["t"]
    late = t > 3.0
    pos_err = np.linalg.norm(log["position_est"][late] - log["position"][late], axis=1)
    att_err = np.degrees(quat_angle(log["q_est"][late], log["q"][late]))
    assert np.max(pos_err) < 0.1
    assert np.sqrt(np.mean(att_err**2)) < 0.5 and np.max(att_err) < 1.5
    final = np.array([log["position"][-1][1], log["position"][-1][0], -log["position"][-1][2]])
    assert np.linalg.norm(final - (5.0, 5.0, 1.0)) < 0.2


@pytest.mark.timeout(120)  # the bug this guards against was a hang
def test_a_simulator_that_does_not_want_the_controller_state_runs_past_a_full_inbox(procs):
    """Without the controller state (SimOptions.want_controller_state=False) nothing may pile up unread: 50 s is
    5000 steps, beyond the 4096 frames a simulator-link inbox holds."""
    from dataclasses import replace

    from autopilot.common.exitcodes import ExitCode
    from autopilot.common.simlink.runtime import StopFlag
    from autopilot.common.simlink.transport import ZenohSettings
    from sim import scenario
    from sim.node import SimOptions, SimulatorNode

    port = free_port()
    procs.start("autopilot", autopilot_args(port, "--auto-start", "--exit-on-sim-loss", "--profile", "paper"))
    node = SimulatorNode(replace(scenario.paper(), duration=50.0), SimOptions(want_controller_state=False),
                         ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",)))  # fmt: skip
    assert node.run(StopFlag()) == ExitCode.OK
    assert node.outcome == "completed" and node.sim.k == 5000

"""Several vehicles at once, and the real-time mode's loop statistics."""

import json

import numpy as np

from tests.support.procs import free_port, listener_session, sim_args, wait_for


def test_three_vehicles_fly_at_once(procs):
    runs = []
    for vid in (1, 2, 3):
        port = free_port()
        out = procs.workdir / f"v{vid}"
        sim = procs.start(
            f"sim{vid}", sim_args(port, "--spawn-autopilot", "--out", str(out), "--no-figure", "--json", vehicle_id=vid)
        )
        runs.append((vid, sim, out))
    for vid, sim, out in runs:
        assert sim.wait(180) == 0, sim.output()
        s = json.loads((out / "summary.json").read_text())
        assert s["all_waypoints_reached"] and s["link"]["outcome"] == "completed", (vid, s)
        with np.load(out / "log.npz") as log:
            final = log["position"][-1]
            assert np.linalg.norm(np.array([final[1], final[0], -final[2]]) - (5.0, 5.0, 1.0)) < 0.1


def test_realtime_run_reports_loop_statistics(procs):
    port = free_port()
    out = procs.workdir / "rt"
    sim = procs.start(
        "sim",
        sim_args(
            port, "--realtime", "--duration", "4", "--spawn-autopilot", "--out", str(out), "--no-figure", "--json"
        ),
    )
    session = listener_session(port)
    status: dict = {}

    def on_status(sample):
        status.update(json.loads(sample.payload.to_bytes()))

    session.declare_subscriber("vehicle/1/status/autopilot", on_status)
    try:
        assert wait_for(lambda: (status.get("loop") or {}).get("period_ms") is not None, 20), sim.output()
        assert sim.wait(30) in (0, 1), sim.output()  # 4 s is not long enough for the mission
    finally:
        session.close()
    loop = status["loop"]
    assert status["mode"] == "realtime" and loop["target_period_ms"] == 10.0
    for key in ("period_ms", "period_error_ms", "sensor_to_actuator_latency_ms"):
        stats = loop[key]
        assert stats["n"] > 10 and 0 <= stats["p50"] <= stats["p99"] <= stats["max"], key
    assert 5.0 < loop["period_ms"]["p50"] < 20.0  # a 100 Hz loop (not a timing bound: a sanity check)
    s = json.loads((out / "summary.json").read_text())
    assert s["link"]["mode"] == "realtime" and s["link"]["sensor_to_actuator_ms"]["n"] > 100

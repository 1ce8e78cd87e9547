"""The paper's flight (built-in scenario ``paper``) with the ASMC, and the PD baseline on the same run."""

import math

import numpy as np

from autopilot.common.simlink.messages import FLAG_FINISHED
from tests.support.helpers import paper_flight


def test_asmc_flies_the_paper_mission():
    r = paper_flight("asmc")
    s = r.summary
    assert s["all_waypoints_reached"]
    assert [w["index"] for w in s["waypoints"]] == [0, 1, 2]
    times = [w["reached_at_s"] for w in s["waypoints"]]
    assert all(t is not None for t in times) and times == sorted(times)
    assert math.dist(s["final_position"], (5.0, 5.0, 1.0)) < 0.1
    assert s["attitude_error_deg"]["rms"] < 1.0  # against the command the ASMC is given (issue bound)
    assert s["rotor_commands_valid"]
    log = r.log
    assert np.all(np.isfinite(log["motor_cmd"])) and np.all((log["motor_cmd"] >= 0) & (log["motor_cmd"] <= 1))
    assert log["flags"][-1] & FLAG_FINISHED


def test_pure_law_gain_keeps_growing_slowly_as_the_paper_reports():
    s = paper_flight("asmc").summary
    assert s["ka_monotone"]
    ka = np.array(s["ka_final"])
    # docs/vehicle-model.md §6: Γ = 0.01 barely raises Ka (≈ 0.1005 after the flight); it never stops growing
    assert np.all(ka > 0.1) and np.all(ka < 0.102)
    Ka = paper_flight("asmc").log["Ka"]
    assert np.all(Ka[-1] > Ka[len(Ka) // 2])


def test_asmc_tracks_its_command_better_than_the_pd_baseline():
    a = paper_flight("asmc").summary
    p = paper_flight("pd").summary
    assert p["all_waypoints_reached"]
    assert a["attitude_error_deg"]["rms"] * 3 < p["attitude_error_deg"]["rms"]
    assert a["ka_final"] is not None and p["ka_final"] is None


def test_torque_command_switches_at_high_frequency():
    """Fig. 2's torque is a switching signal: sign(s) flips often once sliding, at the sampling rate."""
    log = paper_flight("asmc").log
    s = log["s"][log["t"] > 20.0]
    flips = np.sum(np.diff(np.sign(s), axis=0) != 0, axis=0)
    assert np.all(flips > 100)  # of ~1000 samples in the last 10 s

"""The unknown-bound claim (paper §3.2): with a disturbance larger than K0 can reject, Ka grows until it dominates.

A constant torque whose effect on ṡ (∂f1/∂x2 B d ≈ −½ J⁻¹ d near zero error) is 3 K0 on every axis switches on
while the vehicle hovers. Γ = 1 makes Ka need about √(2/Γ) ≈ 1.4 s to cross it.
"""

from dataclasses import replace

import numpy as np

from sim import runner
from sim.disturbances import DisturbanceParams
from sim.scenario import Scenario
from sim.summary import quat_angle

K0 = 0.1
J = (0.015, 0.015, 0.02)
STEP_AT = 4.0
D = tuple(3.0 * K0 * 2.0 * j for j in J)  # |½ J⁻¹ d| = 3 K0


def _scenario(controller: str) -> Scenario:
    return Scenario(
        name="unknown-bound",
        waypoints=((0.0, 0.0, 1.0, 0.0),),
        duration=16.0,
        controller=controller,
        controller_tables={"asmc": {"Gamma": [1.0, 1.0, 1.0]}},  # the paper's gains but Γ = 1
        disturbances=replace(DisturbanceParams.none(), step_time=STEP_AT, step_torque=D),
    )


def _error_deg(log):
    return np.degrees(quat_angle(log["q"], log["q_ref"]))


def test_gain_grows_past_the_disturbance_then_stops_and_error_vanishes():
    log = runner.fly(_scenario("asmc")).log
    t, Ka = log["t"], log["Ka"]
    effect = 3.0 * K0
    err = _error_deg(log)
    assert np.max(err[(t > 1.0) & (t < STEP_AT)]) < 0.2  # calm before the step
    for i in range(3):
        crossed = np.nonzero(Ka[:, i] > effect)[0]
        assert crossed.size, f"Ka[{i}] never exceeded the disturbance effect"
        t_cross = t[crossed[0]]
        assert t_cross - STEP_AT >= 1.0  # Γ chosen so that crossing takes at least a second
        # growth rate while the disturbance dominates vs once Ka dominates it
        before = (t > t_cross - 0.5) & (t < t_cross)
        late = t > t_cross + 4.0
        rate_before = np.mean(np.diff(Ka[before, i])) / 0.01
        rate_late = np.mean(np.diff(Ka[late, i])) / 0.01
        assert rate_late * 10 < rate_before, (i, rate_before, rate_late)
        assert Ka[-1, i] < 2 * effect  # it stopped near the bound, not far beyond
    assert np.max(err[t > STEP_AT + 0.5]) > 2.0  # the disturbance did push the attitude away
    # and the attitude error returned near zero: under 3 % of its peak; what remains is the sampled sign law's
    # chattering, whose amplitude grows with Ka (0.53 here, against 0.1 in the calm phase)
    assert np.max(err[t > t[-1] - 3.0]) < min(0.5, 0.03 * np.max(err))


def test_pd_baseline_keeps_a_steady_state_error_on_the_same_run():
    log = runner.fly(_scenario("pd")).log
    err = _error_deg(log)
    late = log["t"] > log["t"][-1] - 3.0
    assert np.min(err[late]) > 1.0  # K1 e = J⁻¹ d leaves a constant error (≈ 1.7° roll/pitch, 6.9° yaw)
    asmc_log = runner.fly(_scenario("asmc")).log
    assert np.max(_error_deg(asmc_log)[late]) * 3 < np.min(err[late])

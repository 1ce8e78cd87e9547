"""Flying in wind, lockstep in-process with the px4 profile (PX4's envelope, the estimator on the simulated
sensors): a 5 m/s steady wind from the west with moderate Dryden turbulence, drag as force and moment."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from autopilot.common.modes import Mode
from autopilot.common.simlink.messages import decode, encode
from autopilot.config import apply_profile
from autopilot.flight_controller import FlightController
from sim import runner, scenario
from sim.runner import through_codec
from sim.simulation import Simulation
from sim.wind import WindParams

WIND = WindParams.from_speed(5.0, 270.0, "moderate")


class WindyFlight:
    def __init__(self, controller: str = "asmc", seed: int = 1, waypoints=scenario.PAPER_WAYPOINTS,
                 auto_start: bool = False) -> None:  # fmt: skip
        self.sc = replace(scenario.paper(), waypoints=waypoints, duration=300.0, seed=seed, wind=WIND)
        self.sim = Simulation(self.sc)
        cfg = apply_profile(runner.flight_controller_config(self.sc, controller), {}, "px4")
        self.fc = FlightController(cfg, runner.mission(self.sc), auto_start=auto_start)
        self.reached: list[int] = []

    def step(self, seconds: float = 0.01) -> None:
        for _ in range(max(1, round(seconds / self.sc.control_period))):
            act, state = self.fc.step(*through_codec(self.sim.sensor_messages()))
            self.sim.apply(decode(encode(act)), decode(encode(state)))
            self.reached += self.fc.take_news().reached

    def hold(self, seconds: float) -> tuple[np.ndarray, np.ndarray]:
        """Take off to 2.5 m, HOLD, let it settle 5 s, then fly ``seconds`` s: the horizontal distance from the
        held position and the air's NED velocity over them."""
        self.step()
        while not self.fc.arm()[0]:  # once the estimator has a state
            self.step(0.1)
        self.fc.set_takeoff_altitude(2.5)
        assert self.fc.set_mode(Mode.TAKEOFF)[0]
        while self.fc.mode is Mode.TAKEOFF:
            self.step(0.1)
        assert self.fc.mode is Mode.HOLD
        anchor = self.fc.commander.task.anchor
        self.step(5.0)
        k0 = self.sim.k
        self.step(seconds)
        log = self.sim.log.arrays()
        p = log["position"][k0:]
        assert self.fc.mode is Mode.HOLD and self.fc.armed and (p[:, 2] < -1.5).all()
        return np.hypot(p[:, 0] - anchor[0], p[:, 1] - anchor[1]), log["wind"][k0:]

    def hold_errors(self, seconds: float) -> np.ndarray:
        e, wind = self.hold(seconds)
        # 60 s hold 13 correlation times of the along-wind gust (σ 3 m/s): its mean is within ±3 m/s of 5 m/s
        assert np.hypot(*wind[:, :2].mean(0)) == pytest.approx(5.0, abs=3.0) and wind[:, 1].std() > 1.0
        return e


@pytest.mark.parametrize("controller", ["asmc", "pd"])
def test_the_paper_mission_completes_in_wind_and_turbulence(controller):
    f = WindyFlight(controller, auto_start=True)
    while not f.fc.guidance.finished and f.fc.time < 60.0:
        f.step(0.1)
    assert f.reached == [0, 1, 2] and f.fc.armed and f.sim.state.position[2] < -0.5


def test_hold_rides_out_the_wind_within_two_and_a_half_metres():
    e = WindyFlight("asmc").hold_errors(60.0)
    assert np.percentile(e, 95) < 2.5


@pytest.mark.parametrize("seed", [1, 2])
def test_hold_keeps_the_horizontal_error_p95_within_1_m(seed):
    e = WindyFlight("asmc", seed).hold_errors(60.0)
    assert np.percentile(e, 95) <= 1.0

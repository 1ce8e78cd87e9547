"""A NaN gyro sample in flight: finite motor commands, Ka kept, one status text for the ground station."""

from __future__ import annotations

import math

import pytest

from autopilot.common.simlink.messages import Slots
from autopilot.flight_controller import FlightController
from sim import runner, scenario
from sim.runner import through_codec
from sim.simulation import Simulation

NAN3 = (math.nan, math.nan, math.nan)


class Flight:
    def __init__(self, controller: str = "asmc") -> None:
        sc = scenario.paper()
        self.sim = Simulation(sc)
        self.fc = FlightController(runner.flight_controller_config(sc, controller), runner.mission(sc), auto_start=True)
        self.texts: list[str] = []

    def step(self, nan_gyro: bool = False):
        sensor, gps, truth = through_codec(self.sim.sensor_messages())
        assert truth is not None
        if nan_gyro:
            # The IMU's gyro is NaN; with truth feedback the controller flies on ODOMETRY's rates: NaN as well.
            sensor = sensor._replace(gyro=NAN3)
            truth = truth._replace(rates=NAN3)
        act, state = self.fc.step(sensor, gps, truth)
        self.sim.apply(act, state)
        news = self.fc.take_news()
        self.texts += list(news.events) + [text for _, text in getattr(news, "alerts", ())]
        return act, state

    def fly(self, seconds: float) -> None:
        for _ in range(round(seconds / 0.01)):
            self.step()


def _law_texts(texts: list[str]) -> list[str]:
    return [t for t in texts if "attitude law" in t]


@pytest.mark.parametrize("controller", ["asmc", "pd"])
def test_a_nan_gyro_sample_gives_finite_motors_and_one_status_text(controller):
    f = Flight(controller)
    f.fly(3.0)
    assert f.fc.armed and not f.fc._idle
    ka = f.fc.asmc_state.Ka
    f.texts.clear()
    act, state = f.step(nan_gyro=True)
    assert all(math.isfinite(x) for x in act.motors) and act.armed
    assert tuple(state.values[Slots.torque]) == (0.0, 0.0, 0.0)
    assert f.fc.asmc_state.Ka == ka  # the last good gains (the PD baseline has none: unchanged K0)
    texts = _law_texts(f.texts)
    assert len(texts) == 1 and "non-finite" in texts[0] and len(texts[0]) <= 50  # one STATUSTEXT
    f.fly(2.0)  # and it flies on
    assert all(math.isfinite(k) for k in f.fc.asmc_state.Ka)
    assert len(_law_texts(f.texts)) == 1


def test_a_persistent_nan_is_reported_rate_limited_not_every_step():
    f = Flight()
    f.fly(3.0)
    ka = f.fc.asmc_state.Ka
    f.texts.clear()
    for _ in range(120):  # 1.2 s of NaN rates
        act, _ = f.step(nan_gyro=True)
        assert all(math.isfinite(x) for x in act.motors)
    assert f.fc.asmc_state.Ka == ka
    assert len(_law_texts(f.texts)) == 1  # at once, then at most every few seconds

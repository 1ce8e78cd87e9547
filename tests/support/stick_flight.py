"""An in-process flight on the real plant flown with stick inputs (MANUAL_CONTROL as the service hands it over),
on simulated time: the manual modes' tests (tests/unit/autopilot/test_manual_modes.py, test_attitude_modes.py)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from autopilot.common.rotations import yaw_from_quat
from autopilot.control.sticks import Sticks
from autopilot.flight_controller import FlightController, FlightControllerConfig
from sim import runner, scenario
from sim.runner import through_codec
from sim.simulation import Simulation

CENTRE = Sticks(0.0, 0.0, 0.0, 0.0)


Configure = Callable[[FlightControllerConfig], FlightControllerConfig]


class StickFlight:
    def __init__(self, duration: float = 200.0, configure: Configure | None = None) -> None:
        """``configure`` changes the paper scenario's controller configuration (e.g. the px4 profile)."""
        self.sc = replace(scenario.paper(), waypoints=((0.0, 0.0, 1.0, 0.0),), duration=duration)
        self.sim = Simulation(self.sc)
        cfg = runner.flight_controller_config(self.sc)
        self.fc = FlightController(configure(cfg) if configure is not None else cfg, ())
        self.events: list[str] = []
        self.alerts: list[tuple[int, str]] = []
        self.fly(0.1, None)

    def fly(self, seconds: float, sticks: Sticks | None = CENTRE, watch: Callable | None = None) -> None:
        """Step for ``seconds`` of simulated time, giving ``sticks`` before each step (None: no input);
        ``watch(state)`` sees the controller's state after each step."""
        for _ in range(round(seconds / self.sc.control_period)):
            if sticks is not None:
                self.fc.set_manual_control(sticks)
            act, state = self.fc.step(*through_codec(self.sim.sensor_messages()))
            self.sim.apply(act, state)
            news = self.fc.take_news()
            self.events += news.events
            self.alerts += news.alerts
            if watch is not None:
                watch(self.fc.state)

    @property
    def pos(self):
        return self.fc.state.position

    @property
    def vel(self):
        return self.fc.state.velocity

    @property
    def yaw(self):
        return yaw_from_quat(self.fc.state.q)

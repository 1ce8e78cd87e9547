"""An in-process vehicle for state-machine tests: the paper scenario's plant and a flight controller stepped
through the real codec, with the commander's news collected as a ground station would receive it."""

from dataclasses import replace

from autopilot.common.simlink.messages import decode, encode
from autopilot.flight_controller import FlightController
from sim import runner, scenario
from sim.runner import through_codec
from sim.simulation import Simulation


class Harness:
    def __init__(
        self,
        waypoints=((0.0, 0.0, 1.0, 0.0),),
        duration=120.0,
        configure=None,
        controller=FlightController,
        **scenario_fields,
    ):
        """``configure`` (FlightControllerConfig → FlightControllerConfig) changes the scenario's configuration,
        ``controller`` (config, mission → flight controller) makes the controller, ``scenario_fields`` replace the
        paper scenario's (e.g. ``seed``, ``sensors``)."""
        self.sc = replace(scenario.paper(), waypoints=waypoints, duration=duration, **scenario_fields)
        self.sim = Simulation(self.sc)
        cfg = runner.flight_controller_config(self.sc)
        self.fc = controller(configure(cfg) if configure else cfg, runner.mission(self.sc))
        self.last_motors = (0.0,) * 4
        self.events: list[str] = []  # the commander's news, as a ground station would receive it
        self.reached: list[int] = []
        self.alerts: list[tuple[int, str]] = []  # (severity, text), e.g. the failsafes' reports
        self.step()

    def step(self, seconds: float = 0.01) -> None:
        for _ in range(max(1, round(seconds / self.sc.control_period))):
            act, state = self.fc.step(*through_codec(self.sim.sensor_messages()))
            act = decode(encode(act))
            self.last_motors = act.motors
            self.sim.apply(act, decode(encode(state)))
            news = self.fc.take_news()
            self.events += news.events
            self.reached += news.reached
            self.alerts += news.alerts

    def run_until(self, predicate, timeout: float) -> float:
        t0 = self.fc.time
        while self.fc.time - t0 < timeout:
            if predicate():
                return self.fc.time - t0
            self.step(0.1)
        raise AssertionError(f"condition not met within {timeout} s (mode {self.fc.mode}, z {self.altitude:.2f})")

    @property
    def altitude(self) -> float:
        return -self.sim.state.position[2]

    @property
    def com(self):
        return self.fc.commander

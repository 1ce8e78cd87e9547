"""In-process runner: the plant and the flight controller in one process, no Zenoh, no MAVLink link.

Each step's messages go through the simulator link's codec (their payloads packed as MAVLink packs them and read
back, :func:`~autopilot.common.simlink.messages.delivered`: exactly what decoding the frames gives), so this loop
differs from the two-process run only by its transport.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace
from typing import NamedTuple

from autopilot import config
from autopilot.common.simlink.messages import (
    HilGps,
    HilSensor,
    Message,
    Odometry,
    delivered,
)
from autopilot.control.guidance import Waypoint, enu_to_ned_waypoint
from autopilot.flight_controller import FlightController, FlightControllerConfig
from sim import failures, scenario
from sim.report import RunResult, result
from sim.scenario import Scenario, ScenarioError
from sim.simulation import Simulation

log = logging.getLogger(__name__)


class Inputs(NamedTuple):
    sensor: HilSensor
    gps: HilGps | None
    truth: Odometry | None


def flight_controller_config(sc: Scenario, controller: str | None = None) -> FlightControllerConfig:
    """The controller's configuration for a scenario: its [asmc] and [reference] tables as the autopilot process
    reads them, with the scenario's controller, feedback, home, control period and controller model."""
    cfg, _ = config.flight_controller_config(dict(sc.controller_tables))
    return replace(cfg, controller=controller or sc.controller, feedback=sc.feedback, home=sc.home,
                   airframe=sc.model or sc.vehicle, control_period=sc.control_period, failures=sc.faults)  # fmt: skip


def mission(sc: Scenario) -> tuple[Waypoint, ...]:
    """The scenario's ENU waypoint rows as the controller's NED waypoints."""
    return tuple(enu_to_ned_waypoint(*row) for row in sc.waypoints)


def load(name_or_path: str) -> Scenario:
    """A scenario with both halves checked: the simulator's tables and the controller's (``ScenarioError``)."""
    sc = scenario.load(name_or_path)
    try:
        flight_controller_config(sc)
    except (TypeError, ValueError, KeyError) as exc:
        raise ScenarioError(f"{name_or_path}: {exc}") from exc
    return sc


def through_codec(messages: list[Message]) -> Inputs:
    """Step k's sensor messages as the link delivers them."""
    sensor, gps, truth = None, None, None
    for msg in messages:
        m = delivered(msg)
        if isinstance(m, HilSensor):
            sensor = m
        elif isinstance(m, HilGps):
            gps = m
        elif isinstance(m, Odometry):
            truth = m
    if sensor is None:
        raise ValueError("a simulation step without HIL_SENSOR")
    return Inputs(sensor, gps, truth)


def fly(sc: Scenario, controller: str | None = None) -> RunResult:
    ctrl = controller or sc.controller
    sim = Simulation(sc)
    fc = FlightController(flight_controller_config(sc, ctrl), mission(sc), auto_start=True)
    t0 = time.perf_counter()
    while not sim.done:
        act, state = fc.step(*through_codec(sim.sensor_messages()))
        sim.apply(delivered(act), delivered(state))
    return result(sim, ctrl, time.perf_counter() - t0, failures=failures.report(sim.failures.history))

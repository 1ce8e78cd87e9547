"""In-process runner: the plant and the flight controller in one process, no Zenoh, no MAVLink link.

Each step's messages go through the simulator link's codec (encoded to MAVLink frames and decoded again), so this
loop differs from the two-process run only by its transport.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from autopilot.flight_controller import FlightController
from autopilot.simlink.messages import HilGps, HilSensor, Message, Odometry, decode, encode
from sim import flightlog
from sim.scenario import Scenario
from sim.simulation import Simulation
from sim.summary import summarize

log = logging.getLogger(__name__)


@dataclass
class RunResult:
    scenario: Scenario
    controller: str
    log: dict[str, np.ndarray]
    summary: dict[str, Any]


class Inputs(NamedTuple):
    sensor: HilSensor
    gps: HilGps | None
    truth: Odometry | None


def through_codec(messages: list[Message], seq: int = 0) -> Inputs:
    """Step k's sensor messages encoded to MAVLink frames and decoded again, as the link delivers them."""
    got: dict[type, Message] = {}
    for i, msg in enumerate(messages):
        m = decode(encode(msg, seq + i))
        got[type(m)] = m
    return Inputs(got[HilSensor], got.get(HilGps), got.get(Odometry))  # type: ignore[arg-type]


def fly(scenario: Scenario, controller: str | None = None) -> RunResult:
    ctrl = controller or scenario.controller
    sim = Simulation(scenario)
    fc = FlightController(scenario.flight_controller_config(ctrl), scenario.mission(), auto_start=True)
    seq = 0
    t0 = time.perf_counter()
    while not sim.done:
        msgs = sim.sensor_messages()
        act, state = fc.step(*through_codec(msgs, seq))
        seq += len(msgs)
        sim.apply(decode(encode(act, seq)), decode(encode(state, seq)))  # type: ignore[arg-type]
        seq += 1
    return result(sim, ctrl, time.perf_counter() - t0)


def result(sim: Simulation, controller: str, wall_seconds: float, **extra: Any) -> RunResult:
    """Summary and arrays of a finished (or stopped) simulation; ``extra`` goes into the summary."""
    sc = sim.scenario
    arrays = sim.log.arrays()
    if len(sim.log):
        summary = summarize(arrays, scenario=sc.name, controller=controller, n_waypoints=len(sc.waypoints),
                            wall_seconds=wall_seconds)  # fmt: skip
    else:
        summary = {"scenario": sc.name, "controller": controller, "sim_seconds": 0.0, "wall_seconds": wall_seconds,
                   "all_waypoints_reached": False, "rotor_commands_valid": True}  # fmt: skip
    summary.update(extra)
    return RunResult(sc, controller, arrays, summary)


def write_report(result: RunResult, out: Path, figure: bool = True) -> list[Path]:
    """summary.json, log.npz and (if matplotlib is installed) figure.png in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "summary.json", out / "log.npz"]
    (out / "summary.json").write_text(json.dumps(result.summary, indent=2) + "\n")
    flightlog.save(out / "log.npz", result.log, waypoints_enu=np.asarray(result.scenario.waypoints).reshape(-1, 4))
    if figure and len(result.log["t"]) > 1:
        try:
            from sim.figure import write_figure
        except ImportError as exc:  # pragma: no cover - depends on the optional plots extra
            log.warning("figure skipped: %s (install the 'plots' extra)", exc)
            return written
        arrays = dict(result.log)
        arrays["waypoints_enu"] = np.asarray(result.scenario.waypoints).reshape(-1, 4)
        write_figure(arrays, out / "figure.png", title=f"{result.scenario.name} — {result.controller.upper()}")
        written.append(out / "figure.png")
    return written

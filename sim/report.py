"""A flight's result and report files (summary.json, log.npz, figure.png), for in-process and two-process runs."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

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

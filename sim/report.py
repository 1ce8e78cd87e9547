"""A flight's result and report files (summary.json, log.npz, figure.png), for in-process and two-process runs."""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from sim.flightlog import FlightLog
from sim.scenario import Scenario
from sim.simulation import Simulation
from sim.summary import summarize_blocks

log = logging.getLogger(__name__)

FIGURE_ROWS = 30_000  # samples a curve in figure.png at most: a flight over 5 min is drawn decimated


@dataclass
class RunResult:
    scenario: Scenario
    controller: str
    flight_log: FlightLog
    summary: dict[str, Any]

    @cached_property
    def log(self) -> dict[str, np.ndarray]:
        """The whole flight log as arrays, built on first use (writing the report never needs them at once)."""
        return self.flight_log.arrays()


def figure_step(rows: int) -> int:
    """Every how many rows figure.png samples a log of ``rows`` rows (1: all of them)."""
    return max(1, math.ceil(rows / FIGURE_ROWS))


def result(sim: Simulation, controller: str, wall_seconds: float, **extra: Any) -> RunResult:
    """Summary of a finished (or stopped) simulation, over its whole flight log read block by block; ``extra``
    goes into the summary."""
    sc = sim.scenario
    n = len(sim.log)
    if n:
        summary = summarize_blocks(
            sim.log.blocks(),
            scenario=sc.name,
            controller=controller,
            n_waypoints=len(sc.waypoints),
            wall_seconds=wall_seconds,
        )
    else:
        summary = {
            "scenario": sc.name,
            "controller": controller,
            "sim_seconds": 0.0,
            "wall_seconds": wall_seconds,
            "all_waypoints_reached": False,
            "rotor_commands_valid": True,
        }
    # what log.npz and figure.png cover: every step of the flight; the figure every n-th of them
    summary["log"] = {
        "rows": n,
        "span_s": [0.0, summary["sim_seconds"]] if n else None,
        "figure_every_nth_row": figure_step(n),
    }
    summary.update(extra)
    return RunResult(sc, controller, sim.log, summary)


def write_report(result: RunResult, out: Path, figure: bool = True) -> list[Path]:
    """summary.json, log.npz (the whole flight) and (if matplotlib is installed) figure.png in ``out``, in memory
    bounded by one block of the log and the figure's at most :data:`FIGURE_ROWS` samples."""
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "summary.json", out / "log.npz"]
    (out / "summary.json").write_text(json.dumps(result.summary, indent=2) + "\n")
    waypoints = np.asarray(result.scenario.waypoints).reshape(-1, 4)
    result.flight_log.save(out / "log.npz", waypoints_enu=waypoints)
    n = len(result.flight_log)
    if figure and n > 1:
        try:
            from sim.figure import write_figure
        except ImportError as exc:  # pragma: no cover - depends on the optional plots extra
            log.warning("figure skipped: %s (install the 'plots' extra)", exc)
            return written
        step = figure_step(n)
        arrays = {**result.flight_log.arrays(step), "waypoints_enu": waypoints}
        title = f"{result.scenario.name} — {result.controller.upper()}"
        write_figure(arrays, out / "figure.png", title=title if step == 1 else f"{title} (1 sample in {step})")
        written.append(out / "figure.png")
    return written

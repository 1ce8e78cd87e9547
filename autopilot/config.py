"""The flight controller's part of a scenario file, so the autopilot process reads the same file as the simulator.

A scenario TOML (sim/scenario.py documents the whole format) holds the controller's tables: ``controller``,
``control_period``, ``feedback``, ``waypoints`` (ENU rows), ``[asmc]`` (with ``preset``), ``[reference]``,
``[home]`` and ``[model]`` (or ``[vehicle]`` when the controller's model equals the plant). This module parses
exactly those and ignores the simulator's tables; the helpers shared with the simulator live in
autopilot/common/scenario_file.py.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from autopilot.common import failures
from autopilot.common.airframe import Airframe
from autopilot.common.geo import DEFAULT_HOME
from autopilot.common.scenario_file import (
    PAPER_WAYPOINTS,
    PROFILES,
    Row,
    controller_name,
    dataclass_from_dict,
    feedback_name,
    home_point,
    positive,
    table_fields,
    waypoint_rows,
)
from autopilot.control import envelope
from autopilot.control.asmc import AsmcParams
from autopilot.control.reference import ReferenceParams
from autopilot.flight_controller import FlightControllerConfig


def asmc_from_table(table: dict[str, Any]) -> AsmcParams:
    table = dict(table)
    preset = table.pop("preset", "paper")
    if preset not in ("paper", "flight_stack"):
        raise ValueError(f"asmc.preset must be 'paper' or 'flight_stack', not {preset!r}")
    base = AsmcParams.paper() if preset == "paper" else AsmcParams()
    if "slew" in table:
        table["slew"] = dataclass_from_dict(ReferenceParams, table.pop("slew"))
    if table.get("ka_max") in ("inf", "none"):
        table["ka_max"] = math.inf
    return replace(base, **table_fields(AsmcParams, table))


def flight_controller_config(data: dict[str, Any]) -> tuple[FlightControllerConfig, tuple[Row, ...]]:
    """The controller configuration and mission rows of a scenario table (the paper's defaults elsewhere)."""
    model_table = data.get("model", data.get("vehicle"))
    cfg = FlightControllerConfig(
        controller=controller_name(data.get("controller", "asmc")),
        asmc=asmc_from_table(data["asmc"]) if "asmc" in data else AsmcParams.paper(),
        reference=dataclass_from_dict(ReferenceParams, data["reference"]) if "reference" in data else ReferenceParams(),
        airframe=Airframe.from_dict(model_table) if model_table is not None else Airframe(),
        control_period=positive("control_period", data.get("control_period", 0.01)),
        feedback=feedback_name(data.get("feedback", "truth")),
        home=home_point(data["home"]) if "home" in data else DEFAULT_HOME,
        failures=failures.schedule(data["faults"]) if "faults" in data else (),
    )
    rows = waypoint_rows(data["waypoints"]) if "waypoints" in data else PAPER_WAYPOINTS
    return cfg, rows


def apply_profile(cfg: FlightControllerConfig, data: dict[str, Any], profile: str) -> FlightControllerConfig:
    """The vehicle the autopilot flies as (docs/px4-compatibility.md §10), on top of a scenario's configuration.

    - ``paper``: the scenario as it is: the paper's guidance, gains, pure ASMC and (unless the scenario says
      otherwise) ideal feedback; no speed or tilt envelope.
    - ``px4``: PX4 multicopter SITL's envelope and defaults (EnvelopeParams, MPC_XY_CRUISE, RTL_RETURN_ALT), the
      flight-stack ASMC preset unless the scenario has an ``[asmc]`` table, and estimated feedback unless the
      scenario names one."""
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, not {profile!r}")
    if profile == "paper":
        return cfg
    return replace(
        cfg,
        asmc=cfg.asmc if "asmc" in data else AsmcParams(),
        feedback=cfg.feedback if "feedback" in data else "estimated",
        position=replace(
            cfg.position,
            max_horizontal_speed=envelope.XY_CRUISE,
            Kpr=envelope.PX4_KPR,
            K3=envelope.PX4_K3,
            K4=envelope.PX4_K4,
        ),
        commander=replace(cfg.commander, rtl_altitude=envelope.RTL_RETURN_ALT),
        envelope=envelope.EnvelopeParams(),
    )

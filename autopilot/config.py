"""The flight controller's part of a scenario file, so the autopilot process reads the same file as the simulator.

A scenario TOML (sim/scenario.py documents the whole format) holds the controller's tables: ``controller``,
``control_period``, ``feedback``, ``waypoints`` (ENU rows), ``[asmc]`` (with ``preset``), ``[reference]``,
``[home]`` and ``[model]`` (or ``[vehicle]`` when the controller's model equals the plant). This module parses
exactly those and ignores the simulator's tables.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

from autopilot.airframe import Airframe, dataclass_from_dict, table_fields
from autopilot.control.asmc import AsmcParams
from autopilot.control.reference import ReferenceParams
from autopilot.flight_controller import CONTROLLERS, FEEDBACK, FlightControllerConfig
from autopilot.geo import DEFAULT_HOME, GeoPoint

Row = tuple[float, float, float, float]

# The seed paper's mission: (x, y, z, heading) in ENU (conventions: Frames and attitude).
PAPER_WAYPOINTS: tuple[Row, ...] = (
    (0.0, 0.0, 1.0, math.pi / 6.0),
    (5.0, 0.0, 1.0, math.pi / 6.0),
    (5.0, 5.0, 1.0, 0.0),
)


class ConfigError(ValueError):
    """A configuration that cannot be used, with the reason."""


def waypoint_rows(rows: Any) -> tuple[Row, ...]:
    out = []
    for i, row in enumerate(rows):
        if not isinstance(row, (list, tuple)) or len(row) != 4:
            raise ValueError(f"waypoint {i}: expected 4 numbers [x, y, z, heading], got {row!r}")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in row):
            raise ValueError(f"waypoint {i}: expected 4 finite numbers [x, y, z, heading], got {row!r}")
        out.append(tuple(float(v) for v in row))
    return tuple(out)  # type: ignore[return-value]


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


def controller_name(value: Any) -> str:
    if value not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}, not {value!r}")
    return value


def feedback_name(value: Any) -> str:
    if value not in FEEDBACK:
        raise ValueError(f"feedback must be one of {FEEDBACK}, not {value!r}")
    return value


def home_point(table: dict[str, Any]) -> GeoPoint:
    try:
        return GeoPoint(float(table["lat"]), float(table["lon"]), float(table["alt"]))
    except (KeyError, TypeError, ValueError):
        raise ValueError("home needs numbers lat, lon (deg) and alt (m AMSL)") from None


def positive(name: str, value: Any) -> float:
    v = float(value)
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"{name} must be a positive number")
    return v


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
    )
    rows = waypoint_rows(data["waypoints"]) if "waypoints" in data else PAPER_WAYPOINTS
    return cfg, rows


def load_scenario_table(name_or_path: str) -> dict[str, Any]:
    """The TOML table of a scenario file; the built-in ``paper`` is the empty table (all defaults)."""
    if name_or_path == "paper":
        return {"name": "paper"}
    path = Path(name_or_path)
    if not path.is_file():
        raise ConfigError(f"{name_or_path}: no such scenario file (built-in: paper)")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    data.setdefault("name", path.stem)
    return data


def parse_rows(text: str, source: str = "<mission>") -> tuple[Row, ...]:
    """A local mission file: one ``x, y, z, heading`` row per line (ENU metres, heading in radians CCW from
    east), commas or spaces between numbers, ``#`` comments and blank lines ignored."""
    rows = []
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").split()
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise ConfigError(f"{source}:{n}: not a number in {raw.strip()!r}") from None
        if len(values) != 4:
            raise ConfigError(f"{source}:{n}: expected 4 values (x, y, z, heading), got {len(values)}")
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"{source}:{n}: values must be finite")
        rows.append(tuple(values))
    if not rows:
        raise ConfigError(f"{source}: no waypoints")
    return tuple(rows)  # type: ignore[return-value]


def load_rows(name_or_path: str) -> tuple[Row, ...]:
    if name_or_path == "paper":
        return PAPER_WAYPOINTS
    path = Path(name_or_path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{name_or_path}: cannot read mission file: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{name_or_path}: not a text file") from None
    return parse_rows(text, str(path))

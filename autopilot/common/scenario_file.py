"""The scenario file and the local mission rows: formats the simulator, the autopilot and the ground station read.

A scenario TOML holds both processes' tables (sim/scenario.py documents the whole format); each process parses its
own tables with these helpers, so a file means the same on both sides. A local mission file is one
``x, y, z, heading`` ENU row per line.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

from autopilot.common.geo import GeoPoint

CONTROLLERS = ("asmc", "pd")  # the paper's ASMC, or IMAV-M's PD baseline
FEEDBACK = ("truth", "estimated")  # ideal feedback from ground truth, or the autopilot's estimator on the sensors
PROFILES = ("px4", "paper")  # the vehicle the autopilot flies as (autopilot/config.py apply_profile)
TURBULENCE = ("none", "light", "moderate", "severe")  # MIL-F-8785C intensities ([wind] turbulence, --turbulence)
DEFAULT_PROFILE = "px4"  # python -m autopilot, SitlStack, the sitl fixture and the fleet; the paper's runs: "paper"

Row = tuple[float, float, float, float]

# The seed paper's mission: (x, y, z, heading) in ENU (docs/conventions.md, Frames and attitude).
PAPER_WAYPOINTS: tuple[Row, ...] = (
    (0.0, 0.0, 1.0, math.pi / 6.0),
    (5.0, 0.0, 1.0, math.pi / 6.0),
    (5.0, 5.0, 1.0, 0.0),
)


class ConfigError(ValueError):
    """A configuration that cannot be used, with the reason."""


def table_fields(cls: type, data: dict[str, Any]) -> dict[str, Any]:
    """Keyword arguments for ``cls`` from a TOML table, with tuples for sequences and unknown keys refused."""
    known = {f.name for f in fields(cls)}
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"unknown {cls.__name__} field(s): {', '.join(sorted(unknown))}")
    return {k: tuple(float(x) for x in v) if isinstance(v, list) else v for k, v in data.items()}


def dataclass_from_dict(cls: type, data: dict[str, Any]) -> Any:
    """Build a (flat) parameter dataclass from a TOML table, refusing unknown keys."""
    return cls(**table_fields(cls, data))


def waypoint_rows(rows: Any) -> tuple[Row, ...]:
    out: list[Row] = []
    for i, row in enumerate(rows):
        if not isinstance(row, (list, tuple)) or len(row) != 4:
            raise ValueError(f"waypoint {i}: expected 4 numbers [x, y, z, heading], got {row!r}")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in row):
            raise ValueError(f"waypoint {i}: expected 4 finite numbers [x, y, z, heading], got {row!r}")
        out.append((float(row[0]), float(row[1]), float(row[2]), float(row[3])))
    return tuple(out)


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


def wind_vector(speed: float, from_deg: float) -> tuple[float, float, float]:
    """The NED velocity of a horizontal wind of ``speed`` m/s blowing *from* ``from_deg`` (clockwise from north,
    as a weather report gives it): it moves towards the opposite direction."""
    a = math.radians(from_deg)
    return (-speed * math.cos(a), -speed * math.sin(a), 0.0)


def parse_wind(text: str) -> tuple[float, float, float]:
    """``N,E,D`` (the air's NED velocity, m/s) or ``SPEED/FROM`` (m/s, and the direction it blows from, deg)."""
    try:
        if "/" in text:
            speed, from_deg = (float(v) for v in text.split("/"))
            out = wind_vector(speed, from_deg)
        else:
            n, e, d = (float(v) for v in text.split(","))
            out = (n, e, d)
    except ValueError:
        raise ValueError(f"wind {text!r}: expected N,E,D (m/s) or SPEED/FROM (m/s / deg)") from None
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"wind {text!r}: values must be finite")
    return out


def wind_table(table: dict[str, Any]) -> tuple[tuple[float, float, float], str]:
    """(steady NED wind, turbulence) of a scenario's ``[wind]`` table: ``steady = [n, e, d]`` or ``speed`` and
    ``from`` (deg), and ``turbulence`` (one of :data:`TURBULENCE`, default none)."""
    unknown = set(table) - {"steady", "speed", "from", "turbulence"}
    if unknown:
        raise ValueError(f"unknown [wind] key(s): {', '.join(sorted(unknown))}")
    if "steady" in table and ("speed" in table or "from" in table):
        raise ValueError("[wind]: give either steady = [n, e, d] or speed and from, not both")
    if "steady" in table:
        v = table["steady"]
        if not isinstance(v, list) or len(v) != 3:
            raise ValueError("[wind] steady must be [north, east, down] in m/s")
        steady = (float(v[0]), float(v[1]), float(v[2]))
    else:
        steady = wind_vector(float(table.get("speed", 0.0)), float(table.get("from", 0.0)))
    turbulence = table.get("turbulence", "none")
    if turbulence not in TURBULENCE:
        raise ValueError(f"[wind] turbulence must be one of {TURBULENCE}, not {turbulence!r}")
    if not all(math.isfinite(x) for x in steady):
        raise ValueError("[wind] values must be finite")
    return steady, turbulence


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
    rows: list[Row] = []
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
        rows.append((values[0], values[1], values[2], values[3]))
    if not rows:
        raise ConfigError(f"{source}: no waypoints")
    return tuple(rows)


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

"""Scenarios: what to fly, on which vehicle, with which controller and disturbances.

Built-in ``paper``: the seed paper's flight (waypoints (0,0,1,π/6), (5,0,1,π/6), (5,5,1,0) in ENU, ideal feedback,
0.01 s control period, 30 s, from rest on the ground at the origin, level, heading 0, IMAV-M's uniform
disturbances, the pure ASMC law of eqs. 24–25). A TOML file can define any other; every table is optional:

    name = "gusty"
    duration = 30.0
    controller = "asmc"            # or "pd"
    feedback = "truth"             # or "estimated"
    seed = 1
    waypoints = [[0, 0, 1, 0.5236], [5, 0, 1, 0.5236]]   # ENU x, y, z, heading (rad)
    [vehicle]        # Airframe fields for the plant (autopilot/common/airframe.py)
    [model]          # Airframe fields for the controller's model (default: same as [vehicle])
    [asmc]           # AsmcParams fields; preset = "paper" or "flight_stack" (default "paper")
    [reference]      # ReferenceParams fields
    [disturbances]   # DisturbanceParams fields
    [wind]           # steady = [n, e, d] m/s (or speed, from = deg), turbulence = "none|light|moderate|severe"
    [aero]           # AeroParams fields (used only with a [wind] table: without one there is no air at all)
    [sensors]        # SensorParams fields
    [initial]        # position = [x, y, z] ENU, heading (rad), velocity = [vx, vy, vz] ENU
    [home]           # lat, lon (deg), alt (m AMSL): origin of the local frame
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from autopilot.common import failures as fl
from autopilot.common import scenario_file as sf
from autopilot.common.airframe import Airframe
from autopilot.common.geo import DEFAULT_HOME, GeoPoint
from autopilot.common.rotations import quat_from_euler_zyx, wrap_pi
from autopilot.common.scenario_file import PAPER_WAYPOINTS, dataclass_from_dict, table_fields
from sim.aero import AeroParams
from sim.disturbances import DisturbanceParams
from sim.plant import PlantState
from sim.sensors import SensorParams
from sim.wind import WindParams

CONTROLLER_TABLES = ("asmc", "reference")  # tables only the flight controller reads


class ScenarioError(ValueError):
    """A scenario file that cannot be used, with the reason."""


@dataclass(frozen=True)
class InitialState:
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ENU, m
    heading: float = 0.0  # rad, counter-clockwise from east
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ENU, m/s

    def plant_state(self) -> PlantState:
        x, y, z = self.position
        vx, vy, vz = self.velocity
        q = quat_from_euler_zyx(0.0, 0.0, wrap_pi(math.pi / 2.0 - self.heading))
        return PlantState((y, x, -z), (vy, vx, -vz), q, on_ground=z <= 0.0)


@dataclass(frozen=True)
class Scenario:
    name: str
    waypoints: tuple[tuple[float, float, float, float], ...] = PAPER_WAYPOINTS  # ENU rows
    duration: float = 30.0  # s
    control_period: float = 0.01  # s
    controller: str = "asmc"
    feedback: str = "truth"  # or "estimated" (the autopilot's estimator on the simulated sensors)
    # The controller's own tables ([asmc], [reference]) as read from the file: the autopilot parses them
    # (autopilot/config.py), so the simulator needs nothing of the controller to load a scenario.
    controller_tables: dict[str, Any] = field(default_factory=dict)
    vehicle: Airframe = field(default_factory=Airframe)
    model: Airframe | None = None  # the controller's model; None = same as the vehicle
    disturbances: DisturbanceParams = field(default_factory=DisturbanceParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    # Wind and the aerodynamics it acts through; None: no air model (the vehicle flies in vacuum, as the paper)
    wind: WindParams | None = None
    aero: AeroParams = field(default_factory=AeroParams)
    initial: InitialState = field(default_factory=InitialState)
    home: GeoPoint = DEFAULT_HOME
    substeps: int = 1  # RK4 sub-steps per control period (test_plant_accuracy shows 1 suffices)
    seed: int = 1
    # [[faults]]: failures at given times; the simulator applies its units, the autopilot its own
    faults: tuple[fl.Scheduled, ...] = ()

    @property
    def steps(self) -> int:
        return round(self.duration / self.control_period)


def with_wind(sc: Scenario, wind: str | None = None, turbulence: str | None = None) -> Scenario:
    """The scenario with the command line's ``--wind`` (N,E,D or SPEED/FROM, see scenario_file.parse_wind) and
    ``--turbulence`` over its own [wind] table; each one given replaces only its own part."""
    if wind is None and turbulence is None:
        return sc
    base = sc.wind or WindParams()
    steady = sf.parse_wind(wind) if wind is not None else base.steady
    return replace(sc, wind=WindParams(steady, turbulence if turbulence is not None else base.turbulence))


def paper() -> Scenario:
    return Scenario(name="paper")


def load(name_or_path: str) -> Scenario:
    """A built-in scenario by name (``paper``), or a TOML scenario file."""
    try:
        data = sf.load_scenario_table(name_or_path)
    except sf.ConfigError as exc:
        raise ScenarioError(str(exc)) from exc
    if name_or_path == "paper":
        return paper()
    try:
        return from_dict(data)
    except (TypeError, ValueError, KeyError) as exc:
        raise ScenarioError(f"{name_or_path}: {exc}") from exc


def from_dict(data: dict[str, Any]) -> Scenario:
    known = {f.name for f in fields(Scenario)} - {"controller_tables"} | set(CONTROLLER_TABLES)
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"unknown key(s): {', '.join(sorted(unknown))}")
    kw: dict[str, Any] = {
        "name": str(data.get("name", "scenario")),
        "controller": sf.controller_name(data.get("controller", "asmc")),
        "feedback": sf.feedback_name(data.get("feedback", "truth")),
        "controller_tables": {k: data[k] for k in CONTROLLER_TABLES if k in data},
    }
    if "waypoints" in data:
        kw["waypoints"] = sf.waypoint_rows(data["waypoints"])
    if "home" in data:
        kw["home"] = sf.home_point(data["home"])
    if "control_period" in data:
        kw["control_period"] = sf.positive("control_period", data["control_period"])
    if "duration" in data:
        kw["duration"] = sf.positive("duration", data["duration"])
    for key in ("seed", "substeps"):
        if key in data:
            kw[key] = int(data[key])
    if "vehicle" in data:
        kw["vehicle"] = Airframe.from_dict(data["vehicle"])
    if "model" in data:
        kw["model"] = Airframe.from_dict(data["model"])
    if "disturbances" in data:
        table = dict(data["disturbances"])
        base_d = DisturbanceParams() if table.pop("uniform", True) else DisturbanceParams.none()
        kw["disturbances"] = replace(base_d, **table_fields(DisturbanceParams, table))
    if "wind" in data:
        steady, turbulence = sf.wind_table(data["wind"])
        kw["wind"] = WindParams(steady, turbulence)
    if "aero" in data:
        kw["aero"] = dataclass_from_dict(AeroParams, data["aero"])
    if "sensors" in data:
        kw["sensors"] = dataclass_from_dict(SensorParams, data["sensors"])
    if "initial" in data:
        kw["initial"] = dataclass_from_dict(InitialState, data["initial"])
    if "faults" in data:
        kw["faults"] = fl.schedule(data["faults"])
    return Scenario(**kw)

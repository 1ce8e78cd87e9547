"""Scenarios: what to fly, on which vehicle, with which controller and disturbances.

Built-in ``paper``: the seed paper's flight (waypoints (0,0,1,π/6), (5,0,1,π/6), (5,5,1,0) in ENU, ideal feedback,
0.01 s control period, 30 s, from rest on the ground at the origin, level, heading 0, IMAV-M's uniform
disturbances, the pure ASMC law of eqs. 24–25). A TOML file can define any other; every table is optional:

    name = "gusty"
    duration = 30.0
    controller = "asmc"            # or "pd"
    seed = 1
    waypoints = [[0, 0, 1, 0.5236], [5, 0, 1, 0.5236]]   # ENU x, y, z, heading (rad)
    [vehicle]        # Airframe fields for the plant (autopilot/airframe.py)
    [model]          # Airframe fields for the controller's model (default: same as [vehicle])
    [asmc]           # AsmcParams fields; preset = "paper" or "flight_stack" (default "paper")
    [reference]      # ReferenceParams fields
    [disturbances]   # DisturbanceParams fields
    [sensors]        # SensorParams fields
    [initial]        # position = [x, y, z] ENU, heading (rad), velocity = [vx, vy, vz] ENU
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from autopilot.airframe import Airframe, dataclass_from_dict, table_fields
from autopilot.control.asmc import AsmcParams
from autopilot.control.guidance import Waypoint, enu_to_ned_waypoint
from autopilot.control.reference import ReferenceParams
from autopilot.control.rotations import quat_from_euler_zyx, wrap_pi
from autopilot.flight_controller import CONTROLLERS, FlightControllerConfig
from autopilot.geo import DEFAULT_HOME, GeoPoint
from sim.disturbances import DisturbanceParams
from sim.plant import PlantState
from sim.sensors import SensorParams

PAPER_WAYPOINTS = ((0.0, 0.0, 1.0, math.pi / 6.0), (5.0, 0.0, 1.0, math.pi / 6.0), (5.0, 5.0, 1.0, 0.0))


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
    asmc: AsmcParams = field(default_factory=AsmcParams.paper)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    vehicle: Airframe = field(default_factory=Airframe)
    model: Airframe | None = None  # the controller's model; None = same as the vehicle
    disturbances: DisturbanceParams = field(default_factory=DisturbanceParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    initial: InitialState = field(default_factory=InitialState)
    home: GeoPoint = DEFAULT_HOME
    substeps: int = 1  # RK4 sub-steps per control period (test_plant_accuracy shows 1 suffices)
    seed: int = 1

    def mission(self) -> tuple[Waypoint, ...]:
        return tuple(enu_to_ned_waypoint(*row) for row in self.waypoints)

    def flight_controller_config(self, controller: str | None = None) -> FlightControllerConfig:
        return FlightControllerConfig(
            controller=controller or self.controller,
            asmc=self.asmc,
            reference=self.reference,
            airframe=self.model or self.vehicle,
            control_period=self.control_period,
        )

    @property
    def steps(self) -> int:
        return round(self.duration / self.control_period)


def paper() -> Scenario:
    return Scenario(name="paper")


BUILTIN = {"paper": paper}


def load(name_or_path: str) -> Scenario:
    """A built-in scenario by name, or a TOML scenario file."""
    if name_or_path in BUILTIN:
        return BUILTIN[name_or_path]()
    path = Path(name_or_path)
    if not path.is_file():
        raise ScenarioError(f"{name_or_path}: no such scenario file (built-in: {', '.join(BUILTIN)})")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from exc
    try:
        return from_dict(data, default_name=path.stem)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{path}: {exc}") from exc


def from_dict(data: dict[str, Any], default_name: str = "scenario") -> Scenario:
    data = dict(data)
    known = {f.name for f in fields(Scenario)}
    unknown = set(data) - known
    if unknown:
        raise ValueError(f"unknown key(s): {', '.join(sorted(unknown))}")
    kw: dict[str, Any] = {"name": str(data.pop("name", default_name))}
    if "waypoints" in data:
        rows = data.pop("waypoints")
        for i, row in enumerate(rows):
            if len(row) != 4 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in row):
                raise ValueError(f"waypoint {i}: expected 4 finite numbers [x, y, z, heading], got {row!r}")
        kw["waypoints"] = tuple(tuple(float(v) for v in row) for row in rows)
    if "controller" in data:
        c = data.pop("controller")
        if c not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, not {c!r}")
        kw["controller"] = c
    for key in ("duration", "control_period"):
        if key in data:
            v = float(data.pop(key))
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{key} must be a positive number")
            kw[key] = v
    for key in ("seed", "substeps"):
        if key in data:
            kw[key] = int(data.pop(key))
    if "vehicle" in data:
        kw["vehicle"] = Airframe.from_dict(data.pop("vehicle"))
    if "model" in data:
        kw["model"] = Airframe.from_dict(data.pop("model"))
    if "asmc" in data:
        table = dict(data.pop("asmc"))
        preset = table.pop("preset", "paper")
        if preset not in ("paper", "flight_stack"):
            raise ValueError(f"asmc.preset must be 'paper' or 'flight_stack', not {preset!r}")
        base = AsmcParams.paper() if preset == "paper" else AsmcParams()
        if "slew" in table:
            table["slew"] = dataclass_from_dict(ReferenceParams, table.pop("slew"))
        if "torque_limit" in table and isinstance(table["torque_limit"], list):
            table["torque_limit"] = tuple(float(v) for v in table["torque_limit"])
        if "ka_max" in table and table["ka_max"] in ("inf", "none"):
            table["ka_max"] = math.inf
        kw["asmc"] = replace(base, **table_fields(AsmcParams, table))
    if "reference" in data:
        kw["reference"] = dataclass_from_dict(ReferenceParams, data.pop("reference"))
    if "disturbances" in data:
        table = data.pop("disturbances")
        base_d = DisturbanceParams() if table.pop("uniform", True) else DisturbanceParams.none()
        kw["disturbances"] = replace(base_d, **table_fields(DisturbanceParams, table))
    if "sensors" in data:
        kw["sensors"] = dataclass_from_dict(SensorParams, data.pop("sensors"))
    if "initial" in data:
        kw["initial"] = dataclass_from_dict(InitialState, data.pop("initial"))
    if "home" in data:
        h = data.pop("home")
        kw["home"] = GeoPoint(float(h["lat"]), float(h["lon"]), float(h["alt"]))
    return Scenario(**kw)


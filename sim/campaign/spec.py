"""What a campaign flies: controller configurations × variations × seeds of one scenario, every flight planned
and checked before the first one starts.

Configurations (``[LABEL=]SPEC``; the label defaults to SPEC, or to the file's stem):

=================  ==============================================================================================
``asmc``           the scenario's own ASMC as its [asmc] table gives it (the paper's pure law for ``paper``)
``pure``           the pure law: ``switching = "sign"``, ``adaptation = "pure"`` (eqs. 24–25)
``bl:ε``           boundary layer: sat(s/ε) instead of sign(s) (``switching = "boundary_layer"``)
``dz[:ε]``         dead-zone adaptation: K̇a = 0 while |s_i| < ε (default ε 0.01), sign switching
``bldz:ε``         both: boundary layer and dead zone with the same ε
``flight_stack``   the flight-stack preset (Ka cap, gated adaptation, large-error mode)
``pd``             IMAV-M's PD baseline on the same reference
``FILE.toml``      a scenario file's ``controller``, [asmc] and [reference] (its other tables are ignored)
=================  ==============================================================================================

``,KEY=VALUE`` after any ASMC spec sets one more [asmc] field (TOML value; a number for ``C``, ``K0``, ``Gamma``
or ``torque_limit`` means every axis): ``pure,Gamma=1`` is the pure law adapting a hundred times faster.

The ASMC tables of a configuration are merged key by key onto the scenario's, so ``bl:0.05`` on a scenario with
``Gamma = 1`` keeps Γ = 1.

Variations (the label is the token itself):

=================  ==============================================================================================
``nominal``        the scenario as it is
``mass±P``         the plant's mass P % above/below the controller's model (which stays the scenario's)
``inertia±P``      the plant's inertia (every axis) P % above/below the controller's model
``step[X][@T]``    a torque step from T s (default 10) whose effect on ṡ, ½ J⁻¹ d, is X K0 (default 3) on every
                   axis: larger than K0 can reject, the paper's unknown-bound case
``rotorE[@T][mN]`` rotor N (default 1) at effectiveness E (0..1) from T s (default 10): the scheduled failure
                   ``motor wrong`` of autopilot/common/failures.py
``estimated``      the autopilot's estimator on the simulated sensors instead of ideal feedback
``noiseK``         estimated feedback with every sensor noise σ (and the gyro bias walk) × K; noise never reaches
                   an ideal-feedback controller, so this variation always uses the estimator
``wind:V[:TURB]``  a steady wind of V m/s from the west (blowing east) with Dryden turbulence TURB (none, light,
                   moderate, severe; default none), and the drag it acts through (sim/wind.py, sim/aero.py)
=================  ==============================================================================================

``all`` stands for :data:`ALL_VARIATIONS`. A flight's seed drives both the disturbance streams (``Scenario.seed``)
and the sensor-noise streams (``SensorParams.seed``); the same seed is the same realisation for every
configuration, so configurations are compared seed by seed.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from autopilot.common import failures as fl
from autopilot.common import scenario_file as sf
from sim import runner
from sim.campaign.jsonable import jsonable
from sim.scenario import Scenario, ScenarioError
from sim.wind import WindParams

DEFAULT_CONFIGS = (
    "pure",
    "bl:0.005",
    "bl:0.01",
    "bl:0.015",
    "bl:0.0175",
    "bl:0.02",
    "bl:0.03",
    "bl:0.05",
    "dz:0.01",
    "pd",
)
ALL_VARIATIONS = (
    "nominal",
    "mass+20",
    "mass-20",
    "inertia+30",
    "inertia-30",
    "step3@10",
    "rotor0.7@10",
    "estimated",
    "noise5",
)
DEFAULT_EVENT_TIME = 10.0  # s, when a step or a rotor failure starts unless the token says


class CampaignError(ValueError):
    """A campaign that cannot be flown, with the reason (raised before any flight starts)."""


@dataclass(frozen=True)
class Config:
    """One controller configuration: the controller and the tables merged onto the scenario's."""

    label: str
    spec: str  # the token it was parsed from
    controller: str | None  # "asmc", "pd", or None: the scenario's own
    tables: Mapping[str, Mapping[str, Any]] = field(default_factory=dict, hash=False)

    @property
    def description(self) -> str:
        a = dict(self.tables.get("asmc", {}))
        extra = {k: v for k, v in a.items() if k not in ("switching", "adaptation", "boundary_layer", "preset")}
        more = "".join(f", {k} = {_short(v)}" for k, v in extra.items())
        if self.spec.split(",")[0].endswith(".toml"):
            return f"{self.controller} from {self.spec.split(',')[0]}{more}"
        if self.controller == "pd":
            return "PD baseline"
        if a.get("preset") == "flight_stack":
            return "flight-stack preset" + more
        bl, dz = a.get("switching") == "boundary_layer", a.get("adaptation") == "dead_zone"
        eps = a.get("boundary_layer")
        if bl and dz:
            return f"boundary layer and dead zone, ε = {eps:g}{more}"
        if bl:
            return f"boundary layer ε = {eps:g}{more}"
        if dz:
            return f"dead-zone adaptation, ε = {eps:g}{more}"
        if "switching" in a:
            return "pure law (eqs. 24–25)" + more
        return "the scenario's ASMC" + more

    def apply(self, sc: Scenario) -> Scenario:
        tables = {k: dict(v) for k, v in sc.controller_tables.items()}
        for name, table in self.tables.items():
            tables[name] = {**tables.get(name, {}), **table}
        return replace(sc, controller=self.controller or sc.controller, controller_tables=tables)


def _short(v: Any) -> str:
    if isinstance(v, (list, tuple)) and len(set(v)) == 1:
        v = v[0]
    return f"{v:g}" if isinstance(v, float) else str(v)


@dataclass(frozen=True)
class Variation:
    """One change of the plant, the feedback, the disturbances or the faults."""

    label: str
    kind: str  # nominal, mass, inertia, step, rotor, estimated, noise, wind
    value: float = math.nan  # relative change (mass, inertia), multiple of K0 (step), effectiveness, noise scale
    at: float | None = None  # s, when a step or a failure starts
    motor: int = 1
    turbulence: str = "none"  # wind: the Dryden intensity

    @property
    def description(self) -> str:
        k, v = self.kind, self.value
        if k == "mass" or k == "inertia":
            return f"plant {k} {v * 100:+g} % against the controller's model"
        if k == "step":
            return f"torque step from {self.at:g} s, {v:g} K0 on ṡ (above what K0 rejects)"
        if k == "rotor":
            return f"rotor {self.motor} at {v * 100:g} % effectiveness from {self.at:g} s (motor wrong)"
        if k == "estimated":
            return "estimated feedback (the autopilot's estimator) instead of ideal feedback"
        if k == "noise":
            return f"estimated feedback, sensor noise × {v:g}"
        if k == "wind":
            return f"{v:g} m/s wind from the west, {self.turbulence} turbulence"
        return "the scenario as given"

    def apply(self, sc: Scenario, K0: Sequence[float]) -> Scenario:
        """The scenario with this variation; ``K0`` is the scenario's own ASMC K0 (the step's unit)."""
        model = sc.model or sc.vehicle
        if self.kind == "mass":
            return replace(sc, vehicle=replace(sc.vehicle, mass=model.mass * (1.0 + self.value)), model=model)
        if self.kind == "inertia":
            jx, jy, jz = (j * (1.0 + self.value) for j in model.inertia)
            inertia = (jx, jy, jz)
            return replace(sc, vehicle=replace(sc.vehicle, inertia=inertia), model=model)
        if self.kind == "step":
            assert self.at is not None
            dx, dy, dz = (2.0 * self.value * k * j for k, j in zip(K0, model.inertia))  # ½ J⁻¹ d = X K0
            d = (dx, dy, dz)
            return replace(sc, disturbances=replace(sc.disturbances, step_time=self.at, step_torque=d))
        if self.kind == "rotor":
            assert self.at is not None
            fault = fl.Scheduled(self.at, fl.parse("motor", "wrong", self.motor, self.value))
            return replace(sc, faults=tuple(sorted((*sc.faults, fault), key=lambda s: s.at)))
        if self.kind == "estimated":
            return replace(sc, feedback="estimated")
        if self.kind == "noise":
            s, k = sc.sensors, self.value
            sensors = replace(
                s,
                gyro_noise=s.gyro_noise * k,
                gyro_bias_walk=s.gyro_bias_walk * k,
                accel_noise=s.accel_noise * k,
                mag_noise=s.mag_noise * k,
                baro_noise=s.baro_noise * k,
                gps_position_noise=s.gps_position_noise * k,
                gps_velocity_noise=s.gps_velocity_noise * k,
            )
            return replace(sc, feedback="estimated", sensors=sensors)
        if self.kind == "wind":
            return replace(sc, wind=WindParams.from_speed(self.value, 270.0, self.turbulence))
        return sc


_NUMBER = r"\d+(?:\.\d*)?|\.\d+"
_RELATIVE = re.compile(rf"(mass|inertia)([+-](?:{_NUMBER}))%?")
_STEP = re.compile(rf"step(?P<x>{_NUMBER})?(?:@(?P<at>{_NUMBER}))?")
_ROTOR = re.compile(rf"rotor(?P<e>{_NUMBER})(?:@(?P<at>{_NUMBER}))?(?:m(?P<motor>\d+))?")
_NOISE = re.compile(rf"noise(?P<k>{_NUMBER})x?")
_WIND = re.compile(rf"wind:(?P<v>{_NUMBER})(?::(?P<turbulence>\w+))?")


def parse_variation(token: str) -> Variation:
    """A variation token (see the module docstring); :class:`CampaignError` for anything else."""
    t = token.strip()
    if t in ("nominal", "estimated"):
        return Variation(t, t)
    if m := _RELATIVE.fullmatch(t):
        rel = float(m.group(2)) / 100.0
        if not rel > -1.0:
            raise CampaignError(f"variation {token!r}: the plant's {m.group(1)} must stay positive")
        return Variation(t, m.group(1), rel)
    if m := _STEP.fullmatch(t):
        x = float(m["x"]) if m["x"] else 3.0
        if not x > 0:
            raise CampaignError(f"variation {token!r}: the step must be a positive multiple of K0")
        return Variation(t, "step", x, float(m["at"]) if m["at"] else DEFAULT_EVENT_TIME)
    if m := _ROTOR.fullmatch(t):
        e, motor = float(m["e"]), int(m["motor"]) if m["motor"] else 1
        try:
            fl.parse("motor", "wrong", motor, e)
        except fl.FailureError as exc:
            raise CampaignError(f"variation {token!r}: {exc}") from None
        return Variation(t, "rotor", e, float(m["at"]) if m["at"] else DEFAULT_EVENT_TIME, motor)
    if m := _NOISE.fullmatch(t):
        k = float(m["k"])
        if not k >= 0:
            raise CampaignError(f"variation {token!r}: the noise scale must be >= 0")
        return Variation(t, "noise", k)
    if m := _WIND.fullmatch(t):
        turbulence = m["turbulence"] or "none"
        if turbulence not in sf.TURBULENCE:
            raise CampaignError(f"variation {token!r}: turbulence must be one of {', '.join(sf.TURBULENCE)}")
        return Variation(t, "wind", float(m["v"]), turbulence=turbulence)
    raise CampaignError(
        f"unknown variation {token!r} (nominal, mass+20, mass-20, inertia+30, inertia-30, step3@10, rotor0.7@10, "
        "estimated, noise5, wind:5:moderate, or all)"
    )


def _epsilon(spec: str, text: str | None, default: float | None = None) -> float:
    if text is None or text == "":
        if default is None:
            raise CampaignError(f"configuration {spec!r}: needs ε, e.g. {spec.split(':')[0]}:0.01")
        return default
    try:
        eps = float(text)
    except ValueError:
        raise CampaignError(f"configuration {spec!r}: ε {text!r} is not a number") from None
    if not (eps > 0 and math.isfinite(eps)):
        raise CampaignError(f"configuration {spec!r}: ε must be a positive number")
    return eps


VEC3_FIELDS = ("C", "K0", "Gamma", "torque_limit")  # AsmcParams diagonals: a scalar override means every axis


def _override(token: str, item: str) -> tuple[str, Any]:
    key, eq, text = item.partition("=")
    key, text = key.strip(), text.strip()
    if not eq or not key or not text:
        raise CampaignError(f"configuration {token!r}: {item!r} is not KEY=VALUE")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text  # a bare word: a string such as boundary_layer
    if key in VEC3_FIELDS and isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [float(value)] * 3
    return key, value


def parse_config(token: str) -> Config:
    """A configuration token ``[LABEL=]SPEC[,KEY=VALUE...]`` (see the module docstring); :class:`CampaignError`
    otherwise."""
    head, *items = token.strip().split(",")
    label, eq, spec = head.partition("=")
    if not eq:
        label, spec = "", label
    spec, label = spec.strip(), label.strip()
    if eq and not label:
        raise CampaignError(f"configuration {token!r}: empty label before '='")
    config = _parse_spec(token, spec, label or (spec if not items else token.strip()))
    if not items:
        return config
    if config.controller == "pd":
        raise CampaignError(f"configuration {token!r}: KEY=VALUE sets [asmc] fields, and pd has none")
    asmc = {**config.tables.get("asmc", {}), **dict(_override(token, item) for item in items)}
    return replace(
        config,
        spec=token.strip() if not eq else token.strip().partition("=")[2],
        tables={**config.tables, "asmc": asmc},
    )


def _parse_spec(token: str, spec: str, label: str) -> Config:
    if spec.endswith(".toml"):
        try:
            data = sf.load_scenario_table(spec)
            controller = sf.controller_name(data.get("controller", "asmc"))
        except (sf.ConfigError, ValueError) as exc:
            raise CampaignError(f"configuration {token!r}: {exc}") from None
        tables: dict[str, Mapping[str, Any]] = {k: dict(data[k]) for k in ("asmc", "reference") if k in data}
        return Config(label if label != spec else Path(spec).stem, spec, controller, tables)
    name, _, arg = spec.partition(":")
    if name in ("asmc", "pure", "pd", "flight_stack") and arg:
        raise CampaignError(f"configuration {token!r}: {name} takes no ':' argument")
    if name == "asmc":
        return Config(label, spec, "asmc")
    if name == "pure":
        return Config(label, spec, "asmc", {"asmc": {"switching": "sign", "adaptation": "pure"}})
    if name == "pd":
        return Config(label, spec, "pd")
    if name == "flight_stack":
        return Config(label, spec, "asmc", {"asmc": {"preset": "flight_stack"}})
    if name == "bl":
        eps = _epsilon(spec, arg)
        return Config(
            label, spec, "asmc", {"asmc": {"switching": "boundary_layer", "adaptation": "pure", "boundary_layer": eps}}
        )
    if name == "dz":
        eps = _epsilon(spec, arg, 0.01)
        return Config(
            label, spec, "asmc", {"asmc": {"switching": "sign", "adaptation": "dead_zone", "boundary_layer": eps}}
        )
    if name == "bldz":
        eps = _epsilon(spec, arg)
        return Config(
            label,
            spec,
            "asmc",
            {"asmc": {"switching": "boundary_layer", "adaptation": "dead_zone", "boundary_layer": eps}},
        )
    raise CampaignError(
        f"unknown configuration {token!r} (asmc, pure, bl:EPS, dz[:EPS], bldz:EPS, flight_stack, pd, or a "
        "scenario FILE.toml; LABEL=SPEC to name it)"
    )


@dataclass(frozen=True)
class Flight:
    """One planned flight: its place in the plan, what it is, and the exact scenario the runner flies."""

    index: int
    config: str
    variation: str
    seed: int
    scenario: Scenario
    event_time: float | None  # s, when the variation's step or failure starts


@dataclass(frozen=True)
class ControllerFacts:
    """What the campaign's analysis needs of a configuration's resolved controller (from the runner)."""

    controller: str
    switching: str | None  # ASMC only
    adaptation: str | None
    epsilon: float | None  # the boundary layer's ε when switching is boundary_layer
    K0: tuple[float, float, float] | None
    resolved: dict[str, Any]  # the whole resolved flight-controller configuration, for campaign.json


@dataclass(frozen=True)
class CampaignSpec:
    scenario: str  # built-in name or TOML file
    configs: tuple[Config, ...]
    variations: tuple[Variation, ...]
    seeds: tuple[int, ...]
    duration: float | None = None  # s, overrides the scenario's

    def plan(self) -> tuple[Scenario, tuple[Flight, ...], dict[str, ControllerFacts]]:
        """The base scenario, every flight (configurations × variations × seeds, in that nesting) and each
        configuration's resolved controller. Everything a flight needs is built and checked here, so a bad
        configuration fails with :class:`CampaignError` before any flight starts."""
        if not self.configs:
            raise CampaignError("no configuration to fly")
        if not self.variations:
            raise CampaignError("no variation to fly")
        if not self.seeds:
            raise CampaignError("no seed to fly")
        for what, labels in (
            ("configuration", [c.label for c in self.configs]),
            ("variation", [v.label for v in self.variations]),
        ):
            dup = sorted({x for x in labels if labels.count(x) > 1})
            if dup:
                raise CampaignError(f"{what} label(s) given twice: {', '.join(dup)}")
        if len(set(self.seeds)) != len(self.seeds):
            raise CampaignError("a seed is given twice")
        if any(s < 0 for s in self.seeds):
            raise CampaignError("seeds must be >= 0")
        try:
            base = runner.load(self.scenario)
        except ScenarioError as exc:
            raise CampaignError(f"scenario: {exc}") from None
        if self.duration is not None:
            if not (self.duration > 0 and math.isfinite(self.duration)):
                raise CampaignError("duration must be a positive number of seconds")
            base = replace(base, duration=self.duration)
        base_cfg = runner.flight_controller_config(base)
        K0 = tuple(base_cfg.asmc.K0)
        for v in self.variations:
            if v.at is not None and v.at >= base.duration:
                raise CampaignError(
                    f"variation {v.label!r}: starts at {v.at:g} s, after the {base.duration:g} s flight ends"
                )
        facts: dict[str, ControllerFacts] = {}
        flights: list[Flight] = []
        for c in self.configs:
            for v in self.variations:
                try:
                    sc = c.apply(v.apply(base, K0))
                    cfg = runner.flight_controller_config(sc)  # the controller's half, as the runner builds it
                except (TypeError, ValueError, KeyError) as exc:
                    raise CampaignError(f"configuration {c.label!r} with variation {v.label!r}: {exc}") from None
                if c.label not in facts:
                    facts[c.label] = _facts(cfg)
                for seed in self.seeds:
                    seeded = replace(sc, name=base.name, seed=seed, sensors=replace(sc.sensors, seed=seed))
                    flights.append(Flight(len(flights), c.label, v.label, seed, seeded, v.at))
        return base, tuple(flights), facts


def _facts(cfg: Any) -> ControllerFacts:
    a = cfg.asmc
    asmc = cfg.controller == "asmc"
    bl = asmc and a.switching == "boundary_layer"
    resolved = {
        "controller": cfg.controller,
        "asmc": jsonable(a) if asmc else None,
        "pd": jsonable(cfg.pd) if not asmc else None,
        "reference": jsonable(cfg.reference),
    }
    return ControllerFacts(
        cfg.controller,
        a.switching if asmc else None,
        a.adaptation if asmc else None,
        float(a.boundary_layer) if bl else None,
        tuple(a.K0) if asmc else None,
        resolved,
    )


def expand_variations(tokens: Sequence[str]) -> tuple[Variation, ...]:
    out: list[Variation] = []
    for t in tokens:
        for part in ALL_VARIATIONS if t == "all" else (t,):
            out.append(parse_variation(part))
    return tuple(out)


def seed_list(count: int, first: int = 1) -> tuple[int, ...]:
    if count < 1:
        raise CampaignError("--seeds must be at least 1")
    return tuple(range(first, first + count))

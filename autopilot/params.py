"""Parameters: the tunable values of the flight stack, by PX4-style name, with limits and persistence.

The table is generated from the configuration: every field of FlightControllerConfig (and of the groups inside
it) that declares a parameter in its metadata (autopilot/paramspec.py) is one row, or one per axis. The PX4
parameters the vehicle holds without flying them (autopilot/px4_stored_params.py) are rows of the same table,
their values kept by the store itself. Rows are in name order, as PX4 numbers its parameters, so an index depends
only on the set of names. A set is validated, the
new configuration is built (the dataclasses refuse a bad combination) and replaces the flight controller's, so a
change takes effect at the next control step; out-of-range or wrong-type values are refused and the old value
stays. Values persist to a JSON file (when one is given) and are re-applied at start-up; a broken file is
reported and ignored, never half-applied.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.paramspec import BOOL, INT, INT32, OPTIONAL, REAL, REAL32, SHARED, SPEC, Conv, ParamError, Spec
from autopilot.px4_stored_params import STORED_PARAMS, StoredParam

__all__ = ["INT32", "REAL32", "Param", "ParamError", "ParamStore", "Row", "StoredParam", "table"]

log = logging.getLogger("autopilot.params")


class _AbsentError(Exception):
    """The value's optional group is None (the message says why it cannot be set)."""


@dataclass(frozen=True)
class Place:
    """Where a value lives: a field path from the configuration, and for a tuple field the elements it sets (it
    reads the first). ``groups`` has, per step of the path, an optional group's class and refusal, else None."""

    path: tuple[str, ...]
    indices: tuple[int, ...]
    groups: tuple[tuple[type, str] | None, ...]

    def read(self, cfg: Any) -> Any:
        obj = cfg
        for name, group in zip(self.path, self.groups, strict=True):
            obj = getattr(obj, name)
            if obj is None and group is not None:
                obj = group[0]()  # an absent group reads as its defaults
        return obj[self.indices[0]] if self.indices else obj

    def write(self, obj: Any, value: Any, depth: int = 0) -> Any:
        """``obj`` with the value put in place (a new dataclass at each level; each one validates itself)."""
        if depth == len(self.path):
            if not self.indices:
                return value
            elements = list(obj)
            for i in self.indices:
                elements[i] = value
            return tuple(elements)
        name, group = self.path[depth], self.groups[depth]
        sub = getattr(obj, name)
        if sub is None and group is not None:
            raise _AbsentError(group[1])
        return replace(obj, **{name: self.write(sub, value, depth + 1)})


@dataclass(frozen=True)
class Param:
    """One row of the table."""

    name: str  # ≤ 16 characters (MAVLink param_id)
    kind: str  # INT32 or REAL32
    lo: float
    hi: float
    unit: str
    doc: str
    conv: Conv
    place: Place
    also: tuple[Place, ...] = ()  # fields the same value sets too (paramspec.shared), where present
    disarmed_only: bool = False
    px4: bool = True
    modelled: str = "yes"

    def get(self, cfg: Any) -> float:
        return float(self.conv.to_wire(self.place.read(cfg)))

    def apply(self, cfg: Any, value: float) -> Any:
        """The configuration with ``value`` (wire units) in force; raises ParamError or the dataclasses' ValueError."""
        v = self.conv.from_wire(value)
        try:
            cfg = self.place.write(cfg, v)
        except _AbsentError as exc:
            raise ParamError(f"{self.name}: {exc}") from None
        for place in self.also:
            try:
                cfg = place.write(cfg, v)
            except _AbsentError:
                pass  # the group that shares the value is absent: only the declared field holds it
        return cfg


def _fields(cls: type, path: tuple[str, ...] = (), groups: tuple = ()) -> Iterator[tuple[dataclasses.Field, Place]]:
    """Every field of the dataclass ``cls`` and of the dataclasses inside it, in declaration order."""
    for f in dataclasses.fields(cls):
        here, sub = (*path, f.name), _group(f)
        group: tuple[type, str] | None = f.metadata.get(OPTIONAL)
        yield f, Place(here, (), (*groups, group))
        if sub is not None:
            yield from _fields(sub, here, (*groups, group))


def _group(f: dataclasses.Field) -> type | None:
    """The dataclass a field holds, from its declaration: its default's type or its optional group's class.

    Not from its type hint: the compiled build keeps no usable annotations (build_support/compiled.py)."""
    if OPTIONAL in f.metadata:
        return f.metadata[OPTIONAL][0]
    factory: Any = f.default_factory
    if isinstance(factory, type) and dataclasses.is_dataclass(factory):
        return factory
    if dataclasses.is_dataclass(f.default) and not isinstance(f.default, type):
        return type(f.default)
    return None


def _conv(spec: Spec, f: dataclasses.Field) -> Conv:
    if spec.conv is not None:
        return spec.conv
    if spec.axes:
        return REAL
    kind = type(f.default)
    if kind not in (bool, int, float):
        raise TypeError(f"{spec.name}: a {kind.__name__} field needs a converter (paramspec.enum, ...)")
    return BOOL if kind is bool else INT if kind is int else REAL


def _rows(spec: Spec, f: dataclasses.Field, place: Place, also: tuple[Place, ...]) -> Iterator[Param]:
    conv = _conv(spec, f)
    lo = spec.lo if spec.lo is not None else conv.lo
    hi = spec.hi if spec.hi is not None else conv.hi
    if lo is None or hi is None:
        raise TypeError(f"{spec.name}: no range")

    def row(name: str, doc: str, at: Place) -> Param:
        return Param(
            name,
            conv.kind,
            float(lo),
            float(hi),
            spec.unit,
            doc,
            conv,
            at,
            also,
            spec.disarmed_only,
            spec.px4,
            spec.modelled,
        )

    if not spec.axes:
        yield row(spec.name, spec.doc, place)
    for a in spec.axes:
        yield row(f"{spec.name}{spec.sep}{a.suffix}", f"{spec.doc}, {a.doc}", replace(place, indices=a.indices))


def table(root: type = FlightControllerConfig) -> list[Param]:
    """The parameter table of a configuration class, in name order."""
    fields = list(_fields(root))
    shared: dict[str, list[Place]] = {}
    for f, place in fields:
        if SHARED in f.metadata:
            shared.setdefault(f.metadata[SHARED], []).append(place)
    out: list[Param] = []
    for f, place in fields:
        if SPEC in f.metadata:
            spec = f.metadata[SPEC]
            out += _rows(spec, f, place, tuple(shared.pop(spec.name, ())))
    names = [p.name for p in out]
    if shared or len(set(names)) != len(names) or max(map(len, names)) > 16:
        raise TypeError(f"parameter declarations: shared {sorted(shared)} undeclared, or a name twice or too long")
    return sorted(out, key=lambda p: p.name)


Row = Param | StoredParam  # a parameter the configuration holds, or one the store holds without effect


class ParamStore:
    """The parameter table of one vehicle: invariant order (indices), typed values, persistence."""

    def __init__(
        self, fc: FlightController, path: Path | None = None, stored: tuple[StoredParam, ...] = STORED_PARAMS
    ) -> None:
        self.fc = fc
        self.path = path
        rows: list[Row] = [*table(type(fc.config)), *stored]
        self.params = sorted(rows, key=lambda p: p.name)
        self.index = {p.name: i for i, p in enumerate(self.params)}
        if len(self.index) != len(self.params):
            raise TypeError("a stored PX4 parameter is also declared by the configuration")
        self._stored = {p.name: float(p.default) for p in stored}
        self.revision = 0  # counts the values set: whoever mirrors the table compares it (params_service)
        if path is not None:
            self._load(path)

    def __len__(self) -> int:
        return len(self.params)

    def value(self, i: int) -> float:
        p = self.params[i]
        if isinstance(p, StoredParam):
            return self._stored[p.name]
        v = p.get(self.fc.config)
        return float(round(v)) if p.kind == INT32 else v

    def values(self) -> list[float]:
        return [self.value(i) for i in range(len(self.params))]

    def set(self, name: str, value: float) -> float:
        """Apply a value; returns the value now in force. Raises ParamError (old value kept) when refused."""
        i = self.index.get(name)
        if i is None:
            raise ParamError(f"unknown parameter {name}")
        p = self.params[i]
        if isinstance(p, StoredParam):
            why = p.check(value)
            if why is not None:
                raise ParamError(why)
            self._stored[name] = float(value)
            self._changed()
            return self.value(i)
        if not math.isfinite(value):
            raise ParamError(f"{name}: value must be finite")
        if p.kind == INT32 and value != round(value):
            raise ParamError(f"{name}: integer expected")
        if not p.lo <= value <= p.hi:
            raise ParamError(f"{name}: {value:g} out of range [{p.lo:g}, {p.hi:g}]")
        if p.disarmed_only and self.fc.armed:
            raise ParamError(f"{name} can only be changed while disarmed")
        try:
            config = p.apply(self.fc.config, value)
        except ParamError:
            raise
        except (TypeError, ValueError) as exc:  # a dataclass refused the combination
            raise ParamError(f"{name}: {exc}") from None
        self.fc.config = config  # read by the commander, its tasks and the failsafes from the next step
        self._changed()
        return self.value(i)

    def _changed(self) -> None:
        self.revision += 1
        self._save()

    def _save(self) -> None:
        if self.path is None:
            return
        data = {p.name: self.value(i) for i, p in enumerate(self.params)}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=self.path.name, suffix=".tmp")
            with os.fdopen(fd, "w") as f:
                json.dump(data, f, indent=1, sort_keys=True)
            os.replace(tmp, self.path)  # atomic: a crash never leaves a half-written file
        except OSError as exc:  # the value stays in force; only its persistence failed
            log.error("could not save parameters to %s: %s", self.path, exc)

    def _load(self, path: Path) -> None:
        if not path.exists():
            return
        try:
            data = json.loads(path.read_text())
            if not isinstance(data, dict):
                raise ValueError("not a JSON object")
        except (OSError, ValueError) as exc:
            log.error("parameter file %s ignored: %s", path, exc)
            return
        for name, value in data.items():
            try:
                self.set(str(name), float(value))
            except (ParamError, TypeError, ValueError) as exc:
                log.error("parameter file %s: %s kept at its default: %s", path, name, exc)

"""How a configuration field declares the parameter that sets it: name, type, range, unit, description and the
conversion between the value on the wire and the value in the configuration.

A dataclass field carries its declaration in its metadata; :func:`px4` (or :func:`own`) builds the field::

    takeoff_altitude: float = px4(2.5, "MIS_TAKEOFF_ALT", 0.5, 100.0, "m", "take-off altitude above ...")

autopilot/params.py walks FlightControllerConfig for these and builds the parameter table from them, so each
parameter is declared once, beside the value it sets. A 3-tuple field is declared once for all its axes (``axes``:
one parameter per suffix); a field that a parameter declared elsewhere also sets says so with :func:`shared`; an
optional group (None: absent) says with :func:`optional` why its parameters cannot be set while it is absent.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from autopilot.common.rotations import wrap_pi

INT32, REAL32 = "INT32", "REAL32"
SPEC, SHARED, OPTIONAL = "px4_param", "px4_param_shared", "px4_param_optional"  # metadata keys


class ParamError(ValueError):
    pass


@dataclass(frozen=True)
class Conv:
    """The MAVLink type of a parameter and its mapping between the wire value and the configuration's value."""

    kind: str
    to_wire: Callable[[Any], float]
    from_wire: Callable[[float], Any]
    lo: float | None = None  # the range the conversion implies (an enumeration's indices), unless declared
    hi: float | None = None


REAL = Conv(REAL32, float, float)
INT = Conv(INT32, float, int)
BOOL = Conv(INT32, lambda v: 1.0 if v else 0.0, lambda v: bool(int(v)), 0, 1)


def enum(names: tuple[str, ...]) -> Conv:
    """A string field chosen by its index in ``names``."""
    return Conv(INT32, lambda v: float(names.index(v)), lambda v: names[int(v)], 0, len(names) - 1)


def scaled(scale: float) -> Conv:
    """An INT32 in other units than the configuration's (e.g. µs on the wire for seconds inside)."""
    return Conv(INT32, lambda v: float(round(v * scale)), lambda v: float(v) / scale)


def circuit_breaker(magic: int) -> Conv:
    """PX4's circuit breakers: the magic number disables the feature (the configuration's bool is False)."""
    return Conv(INT32, lambda on: 0.0 if on else float(magic), lambda v: int(v) != magic)


def unlimited_at(big: float) -> Conv:
    """A limit that may be off: ``big`` or more on the wire is no limit (math.inf inside), shown as ``big``."""
    return Conv(REAL32, lambda v: min(float(v), big), lambda v: math.inf if v >= big else float(v))


def _wrap_180(v: float) -> float:
    return v if -180.0 <= v <= 180.0 else math.degrees(wrap_pi(math.radians(v)))


WRAP_180 = Conv(REAL32, float, _wrap_180)  # degrees; PX4 wraps an angle outside [-180, 180] instead of refusing it


def read_only(get: Callable[[Any], float], why: str) -> Conv:
    """A value derived from the field (``get``), reported but never set (``why`` is the refusal)."""

    def refuse(v: float) -> Any:
        raise ParamError(why)

    return Conv(REAL32, get, refuse)


@dataclass(frozen=True)
class Axis:
    """One parameter of a 3-tuple field: its name suffix, the elements it sets (it reads the first) and its doc."""

    suffix: str
    indices: tuple[int, ...]
    doc: str


RPY = (Axis("R", (0,), "axis R"), Axis("P", (1,), "axis P"), Axis("Y", (2,), "axis Y"))
XY_Z = (Axis("XY", (0, 1), "horizontal"), Axis("Z", (2,), "vertical"))
OUTPUTS = tuple(Axis(str(n), (n - 1,), f"output {n}") for n in range(1, 9))  # PX4's PWM_MAIN outputs 1-8


@dataclass(frozen=True)
class Spec:
    name: str  # ≤ 16 characters (MAVLink param_id), with the axis suffix
    lo: float | None
    hi: float | None
    unit: str
    doc: str
    conv: Conv | None = None  # None: from the field's type (float REAL32, int INT32, bool 0/1)
    axes: tuple[Axis, ...] = ()
    disarmed_only: bool = False
    px4: bool = True  # PX4's parameter (its name, meaning and default); False: this project's own
    modelled: str = "yes"  # how much of PX4's meaning the vehicle flies (docs/parameters.md)
    sep: str = "_"  # between the name and an axis suffix (PX4's numbered outputs have none: PWM_MAIN_FUNC1)


def px4(
    default: Any, name: str, lo: float | None = None, hi: float | None = None, unit: str = "", doc: str = "", **kw: Any
) -> Any:
    """A dataclass field whose value the PX4 parameter ``name`` sets (``kw``: the other :class:`Spec` fields)."""
    return field(default=default, metadata={SPEC: Spec(name, lo, hi, unit, doc, **kw)})


def own(
    default: Any, name: str, lo: float | None = None, hi: float | None = None, unit: str = "", doc: str = "", **kw: Any
) -> Any:
    """A dataclass field whose value this project's parameter ``name`` (not PX4's) sets."""
    return px4(default, name, lo, hi, unit, doc, px4=False, **kw)


def derived(
    factory: Callable[[], Any],
    name: str,
    lo: float,
    hi: float,
    unit: str,
    doc: str,
    get: Callable[[Any], float],
    why: str,
) -> Any:
    """A dataclass field (built by ``factory``) from which the read-only parameter ``name`` is derived by ``get``;
    a set is refused with ``why``."""
    spec = Spec(name, lo, hi, unit, doc, read_only(get, why), modelled="read-only: derived")
    return field(default_factory=factory, metadata={SPEC: spec})


def shared(default: Any, name: str) -> Any:
    """A dataclass field that the parameter ``name``, declared on another field, sets too (PX4 has one value where
    the configuration keeps two); it is skipped while this field's group is absent."""
    return field(default=default, metadata={SHARED: name})


def optional(group: type, why: str) -> Any:
    """An optional group's dataclass field (default None: absent): its parameters read the defaults of ``group``
    (the field's dataclass), and setting one is refused with ``why``."""
    return field(default=None, metadata={OPTIONAL: (group, why)})

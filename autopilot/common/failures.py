"""Injected failures, PX4's way (MAV_CMD_INJECT_FAILURE): units, types, which side applies each, and which
combinations exist.

A failure is (unit, type, instance, value) with PX4's FAILURE_UNIT and FAILURE_TYPE numbers and PX4's instance
rule (0 = every instance, n = the n-th, 1-based). ``value`` is this project's extension, carried in the
command's param4: a motor's remaining effectiveness for motor ``wrong`` (0..1, default 0.7), the outage length in
seconds for ``mavlink_signal off`` (default 10), the bias of gyro or accel ``wrong`` (rad/s or m/s² added to each
axis), the standard deviation of gyro or accel ``garbage`` (white noise added to each axis) and the growth rate
of gyro or accel ``drift`` (a bias growing linearly from the injection); 0 or NaN, which is what clients send in
an unused param4, take the default (the vehicle's SYS_FAIL_{G,A}_* parameters, autopilot/failure_params.py).
The simulator applies sensor, GPS and motor failures (it owns them); the autopilot applies battery and
MAVLink-link failures (docs/px4-compatibility.md §9 lists every combination and what it does).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any

from autopilot.common.mavlink_dialect import common as m


class Unit(enum.IntEnum):
    GYRO = m.FAILURE_UNIT_SENSOR_GYRO
    ACCEL = m.FAILURE_UNIT_SENSOR_ACCEL
    MAG = m.FAILURE_UNIT_SENSOR_MAG
    BARO = m.FAILURE_UNIT_SENSOR_BARO
    GPS = m.FAILURE_UNIT_SENSOR_GPS
    OPTICAL_FLOW = m.FAILURE_UNIT_SENSOR_OPTICAL_FLOW
    VIO = m.FAILURE_UNIT_SENSOR_VIO
    DISTANCE_SENSOR = m.FAILURE_UNIT_SENSOR_DISTANCE_SENSOR
    AIRSPEED = m.FAILURE_UNIT_SENSOR_AIRSPEED
    BATTERY = m.FAILURE_UNIT_SYSTEM_BATTERY
    MOTOR = m.FAILURE_UNIT_SYSTEM_MOTOR
    SERVO = m.FAILURE_UNIT_SYSTEM_SERVO
    AVOIDANCE = m.FAILURE_UNIT_SYSTEM_AVOIDANCE
    RC_SIGNAL = m.FAILURE_UNIT_SYSTEM_RC_SIGNAL
    MAVLINK_SIGNAL = m.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL


class Kind(enum.IntEnum):
    OK = m.FAILURE_TYPE_OK
    OFF = m.FAILURE_TYPE_OFF
    STUCK = m.FAILURE_TYPE_STUCK
    GARBAGE = m.FAILURE_TYPE_GARBAGE
    WRONG = m.FAILURE_TYPE_WRONG
    SLOW = m.FAILURE_TYPE_SLOW
    DELAYED = m.FAILURE_TYPE_DELAYED
    INTERMITTENT = m.FAILURE_TYPE_INTERMITTENT
    DRIFT = 8  # PX4's FAILURE_TYPE_DRIFT (its test_multicopter_failure_injection.py): not in pymavlink 2.4.50


SENSORS = (Unit.GYRO, Unit.ACCEL, Unit.MAG, Unit.BARO)
SIMULATOR_UNITS = frozenset((*SENSORS, Unit.GPS, Unit.MOTOR))
AUTOPILOT_UNITS = frozenset((Unit.BATTERY, Unit.MAVLINK_SIGNAL))
MOTORS = 4

# What PX4 itself implements (its failure-injection module answers UNSUPPORTED for anything else).
PX4 = {
    **{(u, k): "px4" for u in SENSORS for k in (Kind.OK, Kind.OFF, Kind.STUCK)},
    (Unit.GPS, Kind.OK): "px4",
    (Unit.GPS, Kind.OFF): "px4",
    (Unit.GPS, Kind.STUCK): "px4",
    (Unit.GPS, Kind.WRONG): "px4",
    (Unit.BATTERY, Kind.OK): "px4",
    (Unit.BATTERY, Kind.WRONG): "px4",
    (Unit.MOTOR, Kind.OK): "px4",
    (Unit.MOTOR, Kind.OFF): "px4",
    # a constant bias on all three axes; the sensor keeps publishing, so only the estimator can notice
    (Unit.GYRO, Kind.WRONG): "px4",
    (Unit.ACCEL, Kind.WRONG): "px4",
    # white noise added on each axis (PX4-sized: the vehicle flies through it), a bias growing with time
    **{(u, k): "px4" for u in (Unit.GYRO, Unit.ACCEL) for k in (Kind.GARBAGE, Kind.DRIFT)},
}
# This project's extensions (docs/px4-compatibility.md §9): PX4 answers these UNSUPPORTED.
EXTENSIONS = {
    **{(u, k): "extension" for u in (*SENSORS, Unit.GPS) for k in (Kind.SLOW, Kind.INTERMITTENT)},
    **{(u, Kind.GARBAGE): "extension" for u in (Unit.MAG, Unit.BARO, Unit.GPS)},
    (Unit.MOTOR, Kind.WRONG): "extension",  # partial loss of effectiveness, value = what remains (0..1)
    (Unit.MAVLINK_SIGNAL, Kind.OK): "extension",
    (Unit.MAVLINK_SIGNAL, Kind.OFF): "extension",  # ACK, then silence both ways for value s
}
SUPPORTED = {**PX4, **EXTENSIONS}

DEFAULT_MOTOR_EFFECTIVENESS = 0.7
DEFAULT_OUTAGE_S = 10.0
# Bias of gyro / accel ``wrong`` per axis: small enough for the estimator to learn it (PX4's EKF2_GBIAS_INIT is
# 0.1 rad/s, EKF2_ABL_LIM 0.4 m/s²), so a healthy vehicle holds its altitude through it, as PX4's suite expects.
DEFAULT_GYRO_BIAS = 0.05  # rad/s
DEFAULT_ACCEL_BIAS = 0.3  # m/s²
# Noise of gyro / accel ``garbage`` (σ per axis), sized for PX4's suite check (noisy σ > 2 × healthy σ > σ after
# OK, over 3 s of SCALED_IMU on each axis) against this vehicle's hover (docs/px4-compatibility.md §14). Gyro: the
# 3 s roll/pitch-rate spread of a hovering vehicle is 0.008-0.031 rad/s, and the noise also moves the vehicle itself
# for a few seconds after it ends, more the larger it is: 0.045 passed the check in 20 of 25 measured tries, 0.035
# and 0.06 fewer. Accel: the vertical spread is 0.042-0.096 m/s², so σ
# must exceed √3 × 0.096; 0.25 leaves every measured try above 3 × healthy and its after-effect below 2 ×.
# Growth of ``drift``: it reaches about the default bias in the 20 s PX4's suite injects it for.
DEFAULT_GYRO_NOISE = 0.045  # rad/s
DEFAULT_ACCEL_NOISE = 0.25  # m/s²
DEFAULT_GYRO_DRIFT = 0.0025  # rad/s per s
DEFAULT_ACCEL_DRIFT = 0.015  # m/s² per s
IMU_BIAS_LIMIT = {Unit.GYRO: 2.0, Unit.ACCEL: 20.0}  # the largest magnitude accepted (rad/s, m/s², and per s)
_IMU_DEFAULT = {
    (Unit.GYRO, Kind.WRONG): DEFAULT_GYRO_BIAS,
    (Unit.ACCEL, Kind.WRONG): DEFAULT_ACCEL_BIAS,
    (Unit.GYRO, Kind.GARBAGE): DEFAULT_GYRO_NOISE,
    (Unit.ACCEL, Kind.GARBAGE): DEFAULT_ACCEL_NOISE,
    (Unit.GYRO, Kind.DRIFT): DEFAULT_GYRO_DRIFT,
    (Unit.ACCEL, Kind.DRIFT): DEFAULT_ACCEL_DRIFT,
}
IMU_MAGNITUDE_KINDS = (Kind.WRONG, Kind.GARBAGE, Kind.DRIFT)


class FailureError(ValueError):
    """A failure that cannot be injected, with the reason."""


@dataclass(frozen=True)
class Failure:
    unit: Unit
    kind: Kind
    instance: int = 0  # 0 = all instances
    value: float = math.nan  # extension parameter (see the module docstring)

    @classmethod
    def from_numbers(cls, unit: float, kind: float, instance: float = 0.0, value: float = math.nan) -> Failure:
        """Checked: FailureError for unknown numbers, unsupported combinations and bad instances or values."""
        try:
            u, k = Unit(int(unit)), Kind(int(kind))
        except (ValueError, OverflowError):
            raise FailureError(f"unknown failure unit {unit} or type {kind}") from None
        if (u, k) not in SUPPORTED:
            raise FailureError(f"{u.name.lower()} {k.name.lower()} is not supported")
        inst = int(instance) if math.isfinite(instance) else 0
        if inst < 0 or (u is Unit.MOTOR and inst > MOTORS) or (u is not Unit.MOTOR and inst > 1):
            raise FailureError(f"{u.name.lower()} has no instance {inst}")
        if u is Unit.MOTOR and k is Kind.WRONG:
            value = DEFAULT_MOTOR_EFFECTIVENESS if not math.isfinite(value) else value
            if not 0.0 <= value <= 1.0:
                raise FailureError("motor wrong: effectiveness (param4) must be in [0, 1]")
        elif (u, k) in _IMU_DEFAULT:
            if not math.isfinite(value) or value == 0:
                value = _IMU_DEFAULT[u, k]
            size = abs(value) if k is Kind.WRONG else value  # a bias has a sign; a noise or a drift rate is a size
            if not 0.0 < size <= IMU_BIAS_LIMIT[u]:
                what = {Kind.WRONG: "bias (param4), either sign,", Kind.GARBAGE: "noise (param4)"}.get(
                    k, "drift (param4)"
                )
                raise FailureError(f"{u.name.lower()} {k.name.lower()}: {what} must be in (0, {IMU_BIAS_LIMIT[u]:g}]")
        elif u is Unit.MAVLINK_SIGNAL and k is Kind.OFF:
            value = DEFAULT_OUTAGE_S if not math.isfinite(value) or value == 0 else value
            if not 0.0 < value <= 3600.0:
                raise FailureError("mavlink_signal off: outage (param4) must be in (0, 3600] s")
        else:
            value = math.nan
        return cls(u, k, inst, value)

    @property
    def name(self) -> str:
        inst = f" {self.instance}" if self.instance else ""
        extra = f" {self.value:g}" if math.isfinite(self.value) else ""
        return f"{self.unit.name.lower()}{inst} {self.kind.name.lower()}{extra}"

    def covers(self, instance: int) -> bool:
        """Does it act on ``instance`` (1-based)?"""
        return self.instance in (0, instance)


def parse(unit: str, kind: str, instance: int = 0, value: float = math.nan) -> Failure:
    """A failure from names as a scenario file or PX4's ``failure`` shell command writes them (``gps``, ``off``)."""
    aliases = {
        "gyro": "GYRO",
        "accel": "ACCEL",
        "mag": "MAG",
        "baro": "BARO",
        "gps": "GPS",
        "battery": "BATTERY",
        "motor": "MOTOR",
        "mavlink_signal": "MAVLINK_SIGNAL",
    }
    try:
        u = Unit[aliases.get(unit.lower(), unit.upper())]
        k = Kind[kind.upper()]
    except KeyError:
        raise FailureError(f"unknown failure {unit!r} {kind!r} (units: {', '.join(aliases)})") from None
    return Failure.from_numbers(u, k, instance, value)


@dataclass(frozen=True)
class Scheduled:
    """A failure a scenario file puts in force at simulated time ``at`` (s)."""

    at: float
    failure: Failure


def schedule(rows: Any) -> tuple[Scheduled, ...]:
    """A scenario's ``[[faults]]`` tables: ``at`` (s), ``unit``, ``type``, and optional ``instance`` and ``value``.
    Every process reads the whole list and applies the failures of its own units."""
    if not isinstance(rows, list):
        raise FailureError("faults must be a list of tables ([[faults]])")
    out = []
    for i, row in enumerate(rows):
        if not isinstance(row, dict):
            raise FailureError(f"faults[{i}]: expected a table")
        unknown = set(row) - {"at", "unit", "type", "instance", "value"}
        if unknown:
            raise FailureError(f"faults[{i}]: unknown key(s) {', '.join(sorted(unknown))}")
        try:
            at = float(row["at"])
            f = parse(
                str(row["unit"]), str(row["type"]), int(row.get("instance", 0)), float(row.get("value", math.nan))
            )
        except KeyError as exc:
            raise FailureError(f"faults[{i}]: missing {exc.args[0]!r}") from None
        except FailureError as exc:
            raise FailureError(f"faults[{i}]: {exc}") from None
        except (TypeError, ValueError):
            raise FailureError(f"faults[{i}]: at, instance and value must be numbers") from None
        if not (math.isfinite(at) and at >= 0.0):
            raise FailureError(f"faults[{i}]: at must be a time >= 0 s")
        if f.unit is Unit.MAVLINK_SIGNAL:
            raise FailureError(f"faults[{i}]: a MAVLink outage is injected over MAVLink, not scheduled")
        out.append(Scheduled(at, f))
    return tuple(sorted(out, key=lambda s: s.at))

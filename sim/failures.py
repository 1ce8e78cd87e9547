"""Failures the simulator applies where they live: to the sensor messages it publishes and to the motor commands
it integrates (autopilot/common/failures.py names them; docs/px4-compatibility.md §9 says what each does).

- sensors (gyro, accel, mag, baro): ``off`` publishes NaN with the sensor's HIL_SENSOR fields_updated bits
  cleared; ``stuck`` repeats the last sample from before the failure; ``slow`` updates one step in ten (the value
  held and the bits cleared in between); ``intermittent`` drops half the steps at random. Mag and baro
  ``garbage`` publish uniform noise over a wide range. Gyro and accel keep publishing through their PX4 failures
  (the data still looks plausible): ``wrong`` adds the failure's bias to each axis, ``garbage`` white noise of the
  failure's standard deviation, ``drift`` a bias growing at the failure's rate from the injection.
- GPS: ``off`` publishes no HIL_GPS; ``stuck`` repeats the last fix; ``wrong`` reports a 2-D fix (PX4's SYS_FAIL_GPS_WRG
  default) with the position untouched, as PX4 SITL does; ``garbage`` moves the fix by up to ±1 km; ``slow`` and
  ``intermittent`` as for the sensors.
- motors: ``off`` stops the motor (instance 0: all of them); ``wrong`` leaves it ``value`` of its thrust (the
  speed command scaled by √value, since thrust goes with ω²).

``ok`` clears the unit (or that motor). Random choices are seeded from the scenario, so a run repeats exactly.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from autopilot.common.compiled import python_class
from autopilot.common.failures import MOTORS, SENSORS, Failure, Kind, Unit
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.simlink.messages import HilGps, HilSensor

_BITS = {
    Unit.ACCEL: m.HIL_SENSOR_UPDATED_XACC | m.HIL_SENSOR_UPDATED_YACC | m.HIL_SENSOR_UPDATED_ZACC,
    Unit.GYRO: m.HIL_SENSOR_UPDATED_XGYRO | m.HIL_SENSOR_UPDATED_YGYRO | m.HIL_SENSOR_UPDATED_ZGYRO,
    Unit.MAG: m.HIL_SENSOR_UPDATED_XMAG | m.HIL_SENSOR_UPDATED_YMAG | m.HIL_SENSOR_UPDATED_ZMAG,
    Unit.BARO: m.HIL_SENSOR_UPDATED_ABS_PRESSURE | m.HIL_SENSOR_UPDATED_PRESSURE_ALT,
}
# ± of the uniform noise of mag and baro garbage: twice a typical sensor's range, so most is also out of range
_GARBAGE_RANGE = {Unit.MAG: 8.0, Unit.BARO: 20000.0}
_IMU = (Unit.GYRO, Unit.ACCEL)
SLOW_EVERY = 10
NAN3 = (math.nan, math.nan, math.nan)


@python_class
@dataclass
class Applied:
    """A failure and the simulated time it took effect at (for the log and the report)."""

    failure: Failure
    t: float
    source: str  # "mavlink" (injected by a client) or "scenario" (scheduled)


def report(applied: list[Applied]) -> list[dict[str, object]]:
    """The failures of a run for its summary.json."""
    return [{"t_s": round(a.t, 4), "failure": a.failure.name, "source": a.source} for a in applied]


class FailureSet:
    """The failures in force, applied to one vehicle's messages and commands."""

    def __init__(self, seed: int = 1) -> None:
        self.sensors: dict[Unit, Kind] = {}
        self._size: dict[Unit, float] = {}  # gyro / accel: the bias, noise σ or drift rate of the failure
        self._since: dict[Unit, float | None] = {}  # gyro / accel drift: the sample time it started at, s
        self.gps: Kind | None = None
        self.motors: list[float] = [1.0] * MOTORS  # remaining effectiveness per motor
        self.history: list[Applied] = []
        self._rng = random.Random(f"{seed}/failures")
        self._last_sensor: HilSensor | None = None  # the last sample published before a sensor failed
        self._frozen: dict[Unit, HilSensor] = {}
        self._last_gps: HilGps | None = None
        self._frozen_gps: HilGps | None = None
        self._step = 0
        self._gps_step = 0

    @property
    def active(self) -> bool:
        return bool(self.sensors) or self.gps is not None or any(e != 1.0 for e in self.motors)

    def apply(self, f: Failure, t: float, source: str) -> None:
        """Put ``f`` in force from now on (simulator units only: see failures.SIMULATOR_UNITS)."""
        u, k = f.unit, f.kind
        if u in SENSORS:
            if k is Kind.OK:
                self.sensors.pop(u, None)
                self._frozen.pop(u, None)
                self._size.pop(u, None)
            else:
                self.sensors[u] = k
                if u in _IMU and k in (Kind.WRONG, Kind.GARBAGE, Kind.DRIFT):
                    self._size[u] = f.value
                    self._since[u] = None
                if k is Kind.STUCK and self._last_sensor is not None:
                    self._frozen[u] = self._last_sensor
        elif u is Unit.GPS:
            self.gps = None if k is Kind.OK else k
            self._frozen_gps = self._last_gps if k is Kind.STUCK else None
        elif u is Unit.MOTOR:
            effectiveness = 1.0 if k is Kind.OK else 0.0 if k is Kind.OFF else f.value
            for i in range(MOTORS):
                if f.covers(i + 1):
                    self.motors[i] = effectiveness
        else:
            raise ValueError(f"{f.name} is not applied by the simulator")
        self.history.append(Applied(f, t, source))

    # --- the step's messages -------------------------------------------------------------------------------------

    def sensor(self, s: HilSensor) -> HilSensor:
        self._step += 1
        if not self.sensors:
            self._last_sensor = s
            return s
        accel, gyro, mag = s.accel, s.gyro, s.mag
        pressure, alt, bits = s.abs_pressure, s.pressure_alt, s.updated
        for u, k in self.sensors.items():
            if k is Kind.OFF or (k is Kind.INTERMITTENT and self._rng.random() < 0.5):
                value, bits = None, bits & ~_BITS[u]
            elif k is Kind.STUCK:
                value = self._frozen.get(u, s)
            elif u in _IMU and k in (Kind.WRONG, Kind.GARBAGE, Kind.DRIFT):  # failures.PX4
                value = self._imu(s, u, k)
            elif k is Kind.SLOW:
                if self._step % SLOW_EVERY:
                    value, bits = self._frozen.get(u, s), bits & ~_BITS[u]
                else:
                    value = self._frozen[u] = s
            else:  # GARBAGE
                value = self._garbage(s, u)
            if u is Unit.ACCEL:
                accel = NAN3 if value is None else value.accel
            elif u is Unit.GYRO:
                gyro = NAN3 if value is None else value.gyro
            elif u is Unit.MAG:
                mag = NAN3 if value is None else value.mag
            else:
                pressure = math.nan if value is None else value.abs_pressure
                alt = math.nan if value is None else value.pressure_alt
        return s._replace(accel=accel, gyro=gyro, mag=mag, abs_pressure=pressure, pressure_alt=alt, updated=bits)

    def _imu(self, s: HilSensor, u: Unit, k: Kind) -> HilSensor:
        v, size = (s.gyro if u is Unit.GYRO else s.accel), self._size[u]
        if k is Kind.GARBAGE:
            r = self._rng
            out = (v[0] + r.gauss(0.0, size), v[1] + r.gauss(0.0, size), v[2] + r.gauss(0.0, size))
        else:
            b = size
            if k is Kind.DRIFT:
                t = s.time_usec * 1e-6
                since = self._since[u]
                if since is None:
                    since = self._since[u] = t
                b = size * (t - since)
            out = (v[0] + b, v[1] + b, v[2] + b)
        return s._replace(gyro=out) if u is Unit.GYRO else s._replace(accel=out)

    def _garbage(self, s: HilSensor, u: Unit) -> HilSensor:
        r, span = self._rng, _GARBAGE_RANGE[u]

        def noise3() -> tuple[float, float, float]:
            return (r.uniform(-span, span), r.uniform(-span, span), r.uniform(-span, span))

        if u is Unit.BARO:
            alt = r.uniform(-span, span)
            return s._replace(pressure_alt=alt, abs_pressure=1013.25 * (1.0 - alt / 44330.0) ** 5.255)
        return s._replace(mag=noise3())

    def gps_fix(self, g: HilGps) -> HilGps | None:
        """The fix to publish, or None for none this step."""
        k = self.gps
        if k is None:
            self._last_gps = g
            return g
        if k is Kind.OFF or (k is Kind.INTERMITTENT and self._rng.random() < 0.5):
            return None
        if k is Kind.STUCK:
            frozen = self._frozen_gps or g
            return frozen._replace(time_usec=g.time_usec)
        if k is Kind.WRONG:
            return g._replace(fix_type=2, satellites=4)
        if k is Kind.SLOW:
            self._gps_step += 1
            return g if self._gps_step % SLOW_EVERY == 0 else None
        r = self._rng  # GARBAGE: up to ±1 km off (0.009° of latitude)
        return g._replace(
            lat=g.lat + r.uniform(-0.009, 0.009),
            lon=g.lon + r.uniform(-0.009, 0.009),
            alt=g.alt + r.uniform(-100.0, 100.0),
        )

    def motor_commands(self, commands: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        """Speed commands (ω) after the motor failures: thrust ∝ ω², so effectiveness e scales ω by √e."""
        e = self.motors
        if e[0] == e[1] == e[2] == e[3] == 1.0:
            return commands
        return (
            commands[0] * math.sqrt(e[0]),
            commands[1] * math.sqrt(e[1]),
            commands[2] * math.sqrt(e[2]),
            commands[3] * math.sqrt(e[3]),
        )

"""Sensor health from the sensor stream itself, whatever the controller flies on.

With ideal (truth) feedback the controller's state never degrades, yet a GPS that stops must still clear the GPS
health bit and start the position-loss failsafe, as on a real vehicle: so health is judged here, on the HIL
messages, in both feedback modes. A sensor is unhealthy while

- its HIL_SENSOR fields_updated bits are missing or its values are not finite, for longer than ``timeout``;
- its samples repeat bit for bit for ``stuck_time`` (real sensors are never that quiet);
- its values leave physical bounds, or the estimator rejects it by innovation gating (barometer, magnetometer);

and the GPS while no 3-D fix of finite, plausible values arrived for ``gps_timeout``, or its fix repeats exactly
for ``gps_stuck_fixes`` fixes, or jumps farther than ``gps_jump`` between fixes. Everything runs on simulated time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.common.compiled import python_class
from autopilot.common.failures import Unit
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.simlink.messages import HilGps, HilSensor

BITS = {
    Unit.GYRO: m.MAV_SYS_STATUS_SENSOR_3D_GYRO,
    Unit.ACCEL: m.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
    Unit.MAG: m.MAV_SYS_STATUS_SENSOR_3D_MAG,
    Unit.BARO: m.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
    Unit.GPS: m.MAV_SYS_STATUS_SENSOR_GPS,
}
_UPDATED = {
    Unit.ACCEL: m.HIL_SENSOR_UPDATED_XACC | m.HIL_SENSOR_UPDATED_YACC | m.HIL_SENSOR_UPDATED_ZACC,
    Unit.GYRO: m.HIL_SENSOR_UPDATED_XGYRO | m.HIL_SENSOR_UPDATED_YGYRO | m.HIL_SENSOR_UPDATED_ZGYRO,
    Unit.MAG: m.HIL_SENSOR_UPDATED_XMAG | m.HIL_SENSOR_UPDATED_YMAG | m.HIL_SENSOR_UPDATED_ZMAG,
    Unit.BARO: m.HIL_SENSOR_UPDATED_PRESSURE_ALT,
}
# Beyond these a sample is garbage: a ±16 g accelerometer, a ±2000 °/s gyro, a ±4 gauss magnetometer, and a
# pressure altitude from the Dead Sea to 10 km.
_LIMIT = {Unit.ACCEL: 157.0, Unit.GYRO: 34.9, Unit.MAG: 4.0, Unit.BARO: 1.0e4}
# Nor can a sample differ from the last good one by more than this in one step (0.01 s): 3 000 rad/s², 10 000 m/s³,
# a 0.5-gauss jump, 500 m/s of climb.
_JUMP = {Unit.ACCEL: 100.0, Unit.GYRO: 30.0, Unit.MAG: 0.5, Unit.BARO: 5.0}
_CHECKS = tuple((u, _UPDATED[u], _LIMIT[u], _JUMP[u]) for u in (Unit.ACCEL, Unit.GYRO, Unit.MAG, Unit.BARO))
NAMES = {Unit.GYRO: "Gyro", Unit.ACCEL: "Accel", Unit.MAG: "Compass", Unit.BARO: "Baro", Unit.GPS: "GPS"}  # PX4's


def _plausible(v: tuple[float, ...], limit: float, last: tuple[float, ...] | None, jump: float) -> bool:
    """Every component finite and below ``limit`` in magnitude and, given the ``last`` good sample, moved by less
    than ``jump`` since (a NaN or an infinity fails the comparisons; a loop: 3× faster than all() over a
    generator)."""
    if last is None:
        for x in v:
            if not -limit < x < limit:
                return False
        return True
    for x, y in zip(v, last):  # the same unit's samples: equal lengths
        if not (-limit < x < limit and abs(x - y) < jump):
            return False
    return True


@python_class
@dataclass(frozen=True)
class HealthParams:
    timeout: float = 0.2  # s without a valid sample
    stuck_time: float = 0.5  # s of bit-identical samples
    gps_timeout: float = 0.5  # s without a valid 3-D fix (5 fixes at 10 Hz)
    gps_stuck_fixes: int = 10
    gps_jump: float = 50.0  # m between consecutive fixes
    recover_time: float = 1.0  # s of valid samples before a failed sensor counts as recovered (no flapping)


class _Track:
    __slots__ = ("good_since", "healthy", "last_good", "last_value", "same_since", "why")

    def __init__(self) -> None:
        self.last_good: float | None = None
        self.last_value: tuple | None = None
        self.same_since: float | None = None
        self.good_since: float | None = None  # start of the current run of valid samples
        self.why = "TIMEOUT"  # PX4's word for the last way it went bad: TIMEOUT, STALE, ERR, REJECTED
        self.healthy: bool | None = None  # None until the first sample was judged


class SensorHealth:
    def __init__(self, p: HealthParams = HealthParams()) -> None:
        self.p = p
        self._tracks = {u: _Track() for u in BITS}
        self._checked = tuple(self._tracks[u] for u, *_ in _CHECKS)  # in _CHECKS' order
        self._gps_repeats = 0
        self._gps_last: HilGps | None = None
        self._gps_seen: float | None = None  # when the last fix of any quality arrived
        self.rejected: set[Unit] = set()  # set by the flight controller from the estimator's innovation gates

    def healthy(self, unit: Unit) -> bool:
        return self._tracks[unit].healthy is True

    def failed(self) -> list[Unit]:
        """The sensors judged unhealthy (not merely not judged yet)."""
        return [u for u, tr in self._tracks.items() if tr.healthy is False]

    @property
    def bits(self) -> int:
        """SYS_STATUS health bits of the sensors that are healthy now."""
        out = 0
        for u, bit in BITS.items():
            if self._tracks[u].healthy is True:
                out |= bit
        return out

    def update(self, t: float, s: HilSensor, gps: HilGps | None) -> list[tuple[Unit, bool, str]]:
        """Judge this step's samples; the units whose health changed: (unit, healthy now, why it went bad)."""
        p = self.p
        timeout = p.timeout
        rejected = self.rejected
        changes = []
        samples = (s.accel, s.gyro, s.mag, (s.pressure_alt,))
        updated = s.updated
        for (u, mask, limit, jump), tr, v in zip(_CHECKS, self._checked, samples, strict=True):
            refused = u in rejected if rejected else False
            fresh = (updated & mask) == mask
            last = tr.last_value
            good = tr.last_good
            # in bounds, and steady against the last good sample while that one is recent
            recent = last if good is not None and t - good <= timeout else None
            if not (fresh and not refused and _plausible(v, limit, recent, jump)):
                finite = fresh and all(math.isfinite(x) for x in v)
                tr.why = "TIMEOUT" if not finite else "REJECTED" if refused else "ERR"
                tr.good_since = None
            else:
                if v == last:
                    if tr.same_since is None:
                        tr.same_since = t
                else:
                    tr.same_since = None
                tr.last_value = v
                if tr.same_since is None or t - tr.same_since < p.stuck_time:
                    tr.last_good = t
                    if tr.good_since is None:
                        tr.good_since = t
                else:
                    tr.why = "STALE"
                    tr.good_since = None
            ok = self._ok(tr, t, timeout)
            if ok != tr.healthy:
                if tr.healthy is not None:
                    changes.append((u, ok, tr.why))
                tr.healthy = ok
        changes += self._update_gps(t, gps)
        return changes

    def _ok(self, tr: _Track, t: float, timeout: float) -> bool:
        if tr.last_good is None or t - tr.last_good > timeout:
            return False
        if tr.healthy is False:  # failed: only a steady run of good samples brings it back
            return tr.good_since is not None and t - tr.good_since >= self.p.recover_time
        return True

    def _update_gps(self, t: float, g: HilGps | None) -> list[tuple[Unit, bool, str]]:
        p, tr = self.p, self._tracks[Unit.GPS]
        if g is not None:
            self._gps_seen = t
            valid = (
                g.fix_type >= 3
                and math.isfinite(g.lat)
                and math.isfinite(g.lon)
                and math.isfinite(g.alt)
                and abs(g.lat) <= 90.0
                and abs(g.lon) <= 180.0
            )
            last = self._gps_last
            if valid and last is not None:
                same = (g.lat, g.lon, g.alt, g.velocity) == (last.lat, last.lon, last.alt, last.velocity)
                self._gps_repeats = self._gps_repeats + 1 if same else 0
                dn = (g.lat - last.lat) * 111_320.0
                de = (g.lon - last.lon) * 111_320.0 * math.cos(math.radians(g.lat))
                if math.hypot(dn, de) > p.gps_jump:
                    valid, tr.why = False, "ERR"
            elif not valid:
                tr.why = "NO FIX"
            if valid:
                self._gps_last = g
                if self._gps_repeats < p.gps_stuck_fixes:
                    tr.last_good = t
                    tr.good_since = tr.good_since if tr.good_since is not None else t
                else:
                    tr.why, tr.good_since = "STALE", None
            else:
                tr.good_since = None
        elif self._gps_seen is None or t - self._gps_seen > p.gps_timeout:
            tr.why, tr.good_since = "TIMEOUT", None
        ok = self._ok(tr, t, p.gps_timeout)
        if ok == tr.healthy or (tr.healthy is None and not ok):
            return []  # no fix yet at start-up is not a failure: the GPS is just not healthy yet
        was, tr.healthy = tr.healthy, ok
        return [(Unit.GPS, ok, tr.why)] if was is not None else []

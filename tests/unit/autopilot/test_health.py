"""Sensor health judged on the HIL_SENSOR stream: each way a sensor goes bad, its word, and recovery."""

from __future__ import annotations

import math

import pytest

from autopilot.common.failures import Unit
from autopilot.common.simlink.messages import HIL_SENSOR_ALL_FIELDS, HilSensor
from autopilot.health import _UPDATED, SensorHealth

DT = 0.01


def sample(k: int, **override) -> HilSensor:
    """A plausible, never exactly repeating sample at step k (real sensors are never bit-identical)."""
    e = 1e-4 * math.sin(k)
    fields = dict(
        accel=(0.1 + e, -0.2, -9.81),
        gyro=(0.01, 0.02 + e, -0.01),
        mag=(0.2, 0.0 + e, 0.4),
        abs_pressure=1013.0,
        pressure_alt=10.0 + e,
        temperature=15.0,
    )
    fields.update(override)
    return HilSensor(round(k * DT * 1e6), **fields)


def run(h: SensorHealth, first: int, last: int, **override) -> list[tuple[Unit, bool, str]]:
    changes = []
    for k in range(first, last):
        changes += h.update(k * DT, sample(k, **override), None)
    return changes


def healthy_start() -> SensorHealth:
    h = SensorHealth()
    assert run(h, 0, 100) == []  # becoming healthy at start-up is no news
    assert all(h.healthy(u) for u in (Unit.ACCEL, Unit.GYRO, Unit.MAG, Unit.BARO))
    return h


@pytest.mark.parametrize(
    ("override", "unit", "why"),
    [
        ({"gyro": (math.nan, 0.0, 0.0)}, Unit.GYRO, "TIMEOUT"),
        ({"accel": (0.0, math.inf, -9.8)}, Unit.ACCEL, "TIMEOUT"),
        ({"mag": (0.2, 0.0, 9.0)}, Unit.MAG, "ERR"),  # beyond ±4 gauss
        ({"pressure_alt": -1.0e5}, Unit.BARO, "ERR"),
        ({"updated": HIL_SENSOR_ALL_FIELDS & ~_UPDATED[Unit.MAG]}, Unit.MAG, "TIMEOUT"),  # the sensor is off
    ],
)
def test_a_bad_sensor_fails_after_the_timeout_with_its_reason(override, unit, why):
    h = healthy_start()
    changes = run(h, 100, 119, **override)  # 0.19 s: within the 0.2 s timeout
    assert changes == [] and h.healthy(unit)
    changes = run(h, 119, 130, **override)
    assert changes == [(unit, False, why)]
    assert unit in h.failed() and not h.healthy(unit)


def test_samples_that_jump_keep_a_failed_sensor_from_recovering():
    """In bounds (below 34.9 rad/s) but 32 rad/s from the last good sample every other step (30 allowed): each
    jump restarts the run of good samples, so the gyro never shows the second of them that recovery needs."""
    h = healthy_start()
    assert run(h, 100, 130, gyro=(math.nan,) * 3) == [(Unit.GYRO, False, "TIMEOUT")]
    changes = []
    for k in range(130, 430):
        changes += h.update(k * DT, sample(k, gyro=(0.0, 1e-6 * k, 16.0 if k % 2 else -16.0)), None)
    assert changes == [] and not h.healthy(Unit.GYRO)
    assert run(h, 430, 560) == [(Unit.GYRO, True, "ERR")]  # steady samples bring it back (the word: its last fault)


def test_a_stuck_sensor_is_stale_and_a_rejected_one_says_so():
    h = healthy_start()
    assert run(h, 100, 150, gyro=(0.01, 0.02, -0.01)) == []  # bit-identical for 0.5 s: not yet
    changes = run(h, 150, 200, gyro=(0.01, 0.02, -0.01))
    assert changes == [(Unit.GYRO, False, "STALE")]
    h.rejected = {Unit.BARO}
    assert run(h, 200, 230) == [(Unit.BARO, False, "REJECTED")]


def test_a_failed_sensor_recovers_only_after_a_second_of_good_samples():
    h = healthy_start()
    assert run(h, 100, 130, gyro=(math.nan,) * 3) == [(Unit.GYRO, False, "TIMEOUT")]
    assert run(h, 130, 229) == []  # 0.99 s of good samples: not yet
    assert run(h, 229, 231) == [(Unit.GYRO, True, "TIMEOUT")]
    assert h.healthy(Unit.GYRO) and h.failed() == []

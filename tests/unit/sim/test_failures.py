"""What each injected failure does to the simulator's messages and commands (sim/failures.py)."""

import math
import statistics

import pytest

from autopilot.common.failures import Failure, FailureError, Kind, Unit, parse, schedule
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.simlink.messages import HIL_SENSOR_ALL_FIELDS, HilGps, HilSensor
from sim.failures import SLOW_EVERY, FailureSet


def _sensor(k: int) -> HilSensor:
    return HilSensor(
        k * 10_000,
        (0.1 * k, 0.0, -9.8),
        (0.01 * k, 0.0, 0.0),
        (0.2, 0.0, 0.4 + 0.001 * k),
        955.0 - 0.01 * k,
        488.0 + 0.1 * k,
        15.0,
    )


def _gps(k: int) -> HilGps:
    return HilGps(k * 100_000, 47.0 + 1e-6 * k, 8.0, 500.0, (0.0, 0.0, 0.0), 0.5, 0.8)


def test_sensor_off_publishes_nan_with_its_bits_cleared_and_ok_restores_it():
    fs = FailureSet()
    fs.apply(parse("gyro", "off"), 1.0, "test")
    s = fs.sensor(_sensor(1))
    gyro_bits = m.HIL_SENSOR_UPDATED_XGYRO | m.HIL_SENSOR_UPDATED_YGYRO | m.HIL_SENSOR_UPDATED_ZGYRO
    assert all(math.isnan(x) for x in s.gyro) and s.updated == HIL_SENSOR_ALL_FIELDS & ~gyro_bits
    assert s.accel == _sensor(1).accel  # the others untouched
    fs.apply(parse("gyro", "ok"), 2.0, "test")
    assert fs.sensor(_sensor(2)) == _sensor(2)


def test_stuck_repeats_the_sample_from_before_the_failure():
    fs = FailureSet()
    fs.sensor(_sensor(1))
    fs.apply(parse("baro", "stuck"), 0.01, "test")
    for k in (2, 3, 4):
        s = fs.sensor(_sensor(k))
        assert s.pressure_alt == _sensor(1).pressure_alt and s.gyro == _sensor(k).gyro


def test_slow_updates_one_step_in_ten_and_garbage_leaves_the_range():
    fs = FailureSet(seed=3)
    fs.apply(parse("mag", "slow"), 0.0, "test")
    fresh = [fs.sensor(_sensor(k)).updated & m.HIL_SENSOR_UPDATED_XMAG for k in range(1, 1 + 3 * SLOW_EVERY)]
    assert sum(1 for b in fresh if b) == 3
    fs = FailureSet(seed=3)
    fs.apply(parse("mag", "garbage"), 0.0, "test")
    values = [abs(x) for k in range(50) for x in fs.sensor(_sensor(k)).mag]
    assert max(values) > 4.0  # beyond a ±4 gauss sensor: the health monitor calls it garbage


def test_imu_garbage_adds_white_noise_of_the_failures_sigma_and_keeps_the_sensor_plausible():
    fs = FailureSet(seed=3)
    fs.apply(Failure.from_numbers(Unit.ACCEL, Kind.GARBAGE, 1, 0.5), 0.0, "test")
    errors = [a - b for k in range(4000) for a, b in zip(fs.sensor(_sensor(k)).accel, _sensor(k).accel, strict=True)]
    assert statistics.fmean(errors) == pytest.approx(0.0, abs=0.03)
    assert statistics.pstdev(errors) == pytest.approx(0.5, rel=0.05)
    fs.apply(parse("accel", "ok"), 1.0, "test")
    assert fs.sensor(_sensor(3)) == _sensor(3)


def test_imu_drift_is_a_bias_growing_at_the_failures_rate_from_its_first_sample():
    fs = FailureSet()
    fs.apply(Failure.from_numbers(Unit.GYRO, Kind.DRIFT, 1, 0.01), 0.0, "test")
    start = 100  # the first sample after the injection, at 1.0 s
    offsets = {k: fs.sensor(_sensor(k)).gyro[1] - _sensor(k).gyro[1] for k in range(start, start + 201)}
    assert (
        offsets[start] == 0.0
        and offsets[start + 100] == pytest.approx(0.01)
        and offsets[start + 200] == (pytest.approx(0.02))
    )
    assert fs.sensor(_sensor(start + 300)).gyro[0] - _sensor(start + 300).gyro[0] == pytest.approx(0.03)


def test_random_failures_repeat_with_the_seed():
    def run(seed):
        fs = FailureSet(seed)
        fs.apply(parse("gps", "intermittent"), 0.0, "test")
        return [fs.gps_fix(_gps(k)) is None for k in range(100)]

    assert run(1) == run(1) and run(1) != run(2) and 20 < sum(run(1)) < 80


def test_gps_off_stuck_wrong():
    fs = FailureSet()
    fs.gps_fix(_gps(1))
    fs.apply(parse("gps", "stuck"), 0.1, "test")
    stuck = fs.gps_fix(_gps(5))
    assert stuck is not None and stuck.lat == _gps(1).lat and stuck.time_usec == _gps(5).time_usec
    fs.apply(parse("gps", "wrong"), 0.2, "test")
    wrong = fs.gps_fix(_gps(6))
    assert wrong is not None and wrong.fix_type == 2 and wrong.lat == _gps(6).lat  # PX4: bad fix, position kept
    fs.apply(parse("gps", "off"), 0.3, "test")
    assert fs.gps_fix(_gps(7)) is None


def test_motor_off_and_partial_loss_scale_the_speed_command_by_the_root_of_the_thrust_left():
    fs = FailureSet()
    fs.apply(parse("motor", "wrong", 2, 0.49), 0.0, "test")
    assert fs.motor_commands((100.0, 100.0, 100.0, 100.0)) == pytest.approx((100.0, 70.0, 100.0, 100.0))
    fs.apply(parse("motor", "off", 0), 0.0, "test")  # instance 0: every motor
    assert fs.motor_commands((100.0,) * 4) == (0.0, 0.0, 0.0, 0.0)
    assert [a.failure.name for a in fs.history] == ["motor 2 wrong 0.49", "motor off"]


@pytest.mark.parametrize(
    "rows, message",
    [
        ([{"at": 1, "unit": "gps"}], "missing 'type'"),
        ([{"at": -1, "unit": "gps", "type": "off"}], "at must be"),
        ([{"at": 1, "unit": "airspeed", "type": "off"}], "airspeed off is not supported"),
        ([{"at": 1, "unit": "wheel", "type": "off"}], "unknown failure"),
        ([{"at": 1, "unit": "mag", "type": "wrong"}], "not supported"),
        ([{"at": 1, "unit": "motor", "type": "off", "instance": 5}], "no instance 5"),
        ([{"at": 1, "unit": "motor", "type": "wrong", "value": 2}], "[0, 1]"),
        ([{"at": 1, "unit": "mavlink_signal", "type": "off"}], "over MAVLink"),
        ([{"at": 1, "unit": "gps", "type": "off", "when": 3}], "unknown key"),
    ],
)
def test_bad_schedules_are_refused_with_the_reason(rows, message):
    with pytest.raises(FailureError, match=message.replace("[", r"\[").replace("]", r"\]")):
        schedule(rows)


def test_schedule_sorts_by_time():
    s = schedule([{"at": 5, "unit": "gps", "type": "off"}, {"at": 2, "unit": "motor", "type": "wrong", "instance": 1}])
    assert [x.at for x in s] == [2.0, 5.0] and s[0].failure.value == 0.7


@pytest.mark.parametrize("unit, field, bias", [("gyro", "gyro", 0.05), ("accel", "accel", 0.3)])
def test_imu_wrong_adds_the_default_bias_to_every_axis_and_keeps_publishing(unit, field, bias):
    fs = FailureSet()
    f = parse(unit, "wrong")  # param4 unset: PX4's default magnitude
    assert f.value == bias
    fs.apply(f, 0.0, "test")
    for k in (1, 2, 3):
        clean, s = _sensor(k), fs.sensor(_sensor(k))
        assert getattr(s, field) == pytest.approx(tuple(x + bias for x in getattr(clean, field)))
        assert s.updated == clean.updated  # still looks like a live sensor
        other = "accel" if field == "gyro" else "gyro"
        assert getattr(s, other) == getattr(clean, other)
    fs.apply(parse(unit, "ok"), 1.0, "test")
    assert fs.sensor(_sensor(4)) == _sensor(4)


def test_imu_wrong_takes_param4_as_the_bias_and_refuses_what_is_out_of_range():
    from autopilot.common.failures import Failure, Kind, Unit

    assert Failure.from_numbers(Unit.GYRO, Kind.WRONG, 1, 0.0).value == 0.05  # 0 in param4 means unset
    assert Failure.from_numbers(Unit.ACCEL, Kind.WRONG, 1, -2.0).value == -2.0
    with pytest.raises(FailureError, match="bias"):
        Failure.from_numbers(Unit.ACCEL, Kind.WRONG, 1, 50.0)
    for unit in ("mag", "baro"):  # PX4 has no wrong for them
        with pytest.raises(FailureError, match="not supported"):
            parse(unit, "wrong")
